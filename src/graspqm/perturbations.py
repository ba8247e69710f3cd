"""The trial plan: which perturbed executions each candidate gets.

Per candidate (docs/simulation.md, "Perturbations"): every stable pose of the object (gravity orientation;
the ones where the candidate is infeasible become excluded executions downstream),
every weight variant of the hand x object pair, and draws k = 0, 1, ... of pose noise
on the hand (translation and rotation in the palm frame), optionally with a spread
of the friction coefficient: at least ``samples`` draws, more (up to ``max_draws``)
while the candidate's cluster has fewer than ``min_votes`` voting executions (the
shard decides, :func:`graspqm.simulation.shard.run_shard`). The first draw may be the
nominal grasp (no noise, no friction spread). Draw k holds the hand-held gravity tilt
``gravity_tilts_deg[k mod n_tilts]`` (the palm turns after the lift).

Common random numbers: the noise of draw k of a candidate in a stable pose comes from
the stream ``graspqm.rng.stream(seed, "simulate", grasp_id, "pose", pose, "draw", k)``,
the same for every weight variant and (being a function of k) with the same tilt, so two
variants differ by the variant alone; a draw is the same whichever shard runs it and
whatever else runs.

Noise convention: ``noise_dx, noise_dy, noise_dz`` (m) translate the palm along its
own axes; ``noise_rx, noise_ry, noise_rz`` (rad) are a rotation vector in the palm
frame, applied after the translation; each component is drawn from N(0, sigma).
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from .config import parse_section, setting
from .errors import InputError
from .rng import stream

NOISE_COLUMNS = ("noise_dx", "noise_dy", "noise_dz", "noise_rx", "noise_ry", "noise_rz")
PLAN_COLUMNS = ("grasp_id", "trial", "stable_pose", "weight_variant", "noise_draw", "gravity_tilt_deg",
                *NOISE_COLUMNS, "friction", "nominal")

#: friction factor bounds: a Gaussian spread never makes friction vanish or explode
_FRICTION_FACTOR = (0.1, 3.0)


@dataclass(frozen=True)
class Perturbations:
    """Perturbation parameters (SI units; the config's keys and units are the fields' :func:`~graspqm.config.setting`).

    Attributes
    ----------
    samples : int
        Pose-noise draws per (stable pose, weight variant); K >= 1.
    translation_m : float
        Sigma of each translation component (m).
    rotation_rad : float
        Sigma of each rotation-vector component (rad).
    friction_rel_sigma : float
        Relative sigma of the friction coefficient (0: no spread).
    nominal_first : bool
        The first draw of every (pose, variant) is the nominal grasp.
    min_votes : int
        Voting executions a candidate's cluster should reach: draws go on past ``samples``
        while it has fewer (>= 1).
    max_draws : int
        Most draws per (pose, variant), the redraws included (>= samples; 0 = samples).
    gravity_tilts_deg : tuple of float
        Hold-phase gravity tilts (deg, in [0, 180]); draw k gets ``[k mod n]``.
    settle_fragile : bool
        Stop drawing once the cluster has a stable and an unstable vote (it is Fragile
        whatever follows), even below ``min_votes``.

    The defaults are the schema's (``workflow/schemas/config.schema.yaml``, the paper's study:
    2 samples, 8 votes, up to 48 draws, tilts 0, 45, 90), so a library call without a config
    plans what the workflow does; ``tests/unit/test_config.py`` checks they stay equal.
    """

    samples: int = setting(2, low=1, section="pose_noise")
    translation_m: float = setting(0.005, section="pose_noise")
    rotation_rad: float = setting(math.radians(5.0), unit="deg", section="pose_noise")
    friction_rel_sigma: float = 0.0
    nominal_first: bool = True
    min_votes: int = setting(8, low=1)
    max_draws: int = 48
    gravity_tilts_deg: tuple = setting((0.0, 45.0, 90.0), high=180.0)
    settle_fragile: bool = False

    @property
    def draws_cap(self) -> int:
        """Most draws per (pose, variant)."""
        return max(self.samples, self.max_draws)

    def tilt_deg(self, k) -> np.ndarray:
        """Gravity tilt (deg) of draw ``k`` (array or int): round-robin over the configured tilts."""
        tilts = np.asarray(self.gravity_tilts_deg, dtype=float)
        return tilts[np.asarray(k) % len(tilts)]

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None, source: str | None = None) -> "Perturbations":
        """From the config's ``simulation.perturbations`` (:func:`graspqm.config.parse_section`)::

            {pose_noise: {samples: K, translation_m: 0.005, rotation_deg: 5},
             friction_rel_sigma: 0, nominal_first: true, min_votes: 8, max_draws: 48, ...}

        Raises
        ------
        InputError
            Unknown key, a value of the wrong type or out of its bounds, or ``max_draws``
            (when not 0) below ``pose_noise.samples``.
        """
        pert = parse_section(cls, d, "perturbations", source)
        if pert.max_draws and pert.max_draws < pert.samples:
            raise InputError(source, f"max_draws {pert.max_draws} is below pose_noise.samples {pert.samples}",
                             key="perturbations.max_draws")
        return pert


def enough_votes(pert: Perturbations, draws, votes, stable, unstable):
    """Has a cluster enough after ``draws`` rounds with these votes (arrays or scalars)?

    The draws' stopping rule, one definition for the shard (which stops drawing there,
    counting the headline policy's votes, and stops running noisy trials on through a
    collision once the ``outcome`` policy has its votes) and for the labels (each
    exclusion policy counts the rounds up to where it had enough):
    at least ``samples`` rounds and ``min_votes`` votes, or, with ``settle_fragile``,
    a stable and an unstable vote.
    """
    draws, votes = np.asarray(draws), np.asarray(votes)
    fragile = bool(pert.settle_fragile) & (np.asarray(stable) > 0) & (np.asarray(unstable) > 0)
    return (draws >= pert.samples) & ((votes >= pert.min_votes) | fragile)


def draw_noise(grasp_id: str, pose: int, k: int, pert: Perturbations, seed: int) -> tuple[np.ndarray, float, bool]:
    """Draw ``k`` of a candidate in stable pose ``pose``: (noise (6,), friction factor, nominal).

    One stream per (grasp_id, pose, k), shared by every weight variant and tilt (common
    random numbers); the redraws k >= samples continue the same sequence of streams.
    """
    nominal = k == 0 and pert.nominal_first
    if nominal:
        return np.zeros(6), 1.0, True
    z = stream(seed, "simulate", grasp_id, "pose", int(pose), "draw", int(k)).standard_normal(7)
    sig = np.array([pert.translation_m] * 3 + [pert.rotation_rad] * 3)
    factor = float(np.clip(1.0 + pert.friction_rel_sigma * z[6], *_FRICTION_FACTOR))
    return z[:6] * sig, factor, False


def trial_number(pose_index: int, variant_index: int, k: int, n_variants: int, pert: Perturbations) -> int:
    """``trial`` = (pose index x n_variants + variant index) x draws cap + k: unique per candidate."""
    return (pose_index * n_variants + variant_index) * pert.draws_cap + k


#: One row of the trial plan (:data:`PLAN_COLUMNS`), as :func:`trial_rows` gives it.
PlannedTrial = namedtuple("PlannedTrial", PLAN_COLUMNS)


def trial_rows(grasp_id: str, stable_poses: Sequence[int], variants: Mapping[str, float], pert: Perturbations,
               seed: int, draws: Sequence[int]) -> list[PlannedTrial]:
    """The trials of draws ``draws`` of one candidate, by pose, variant, draw: the rows of
    :func:`plan_trials` without a DataFrame (the shard plans one round at a time, and
    building a frame per round cost more than some physics phases)."""
    rows = []
    names = list(variants)
    for pi, pose in enumerate(stable_poses):
        pose = int(pose)
        drawn = {k: draw_noise(grasp_id, pose, k, pert, seed) for k in draws}  # one stream per (pose, k): every variant
        for vi, v in enumerate(names):
            for k in draws:
                noise, factor, nominal = drawn[k]
                rows.append(PlannedTrial(grasp_id, trial_number(pi, vi, k, len(names), pert), pose, v, int(k),
                                         float(pert.tilt_deg(k)), *(float(x) for x in noise),
                                         float(variants[v]) * factor, nominal))
    return rows


def plan_trials(
    grasp_ids: Sequence[str],
    stable_poses: Sequence[int],
    variants: Mapping[str, float],
    perturbations: Perturbations | Mapping[str, Any] | None,
    seed: int,
    draws: Sequence[int] | None = None,
) -> pd.DataFrame:
    """Every trial of the given draws of every candidate, with its perturbation.

    Parameters
    ----------
    grasp_ids : sequence of str
        Candidates, in the order their trials are listed.
    stable_poses : sequence of int
        Stable pose ids of the object (all of them).
    variants : mapping of str to float
        Weight variant name -> its nominal friction coefficient.
    perturbations : Perturbations or its config dict
    seed : int
        The config seed.
    draws : sequence of int, optional
        Draw indices k (default ``range(samples)``, the planned draws; the shard adds
        redraws one round at a time).

    Returns
    -------
    DataFrame
        :data:`PLAN_COLUMNS`, one row per trial, by candidate, pose, variant, draw;
        ``trial`` from :func:`trial_number`.
    """
    pert = perturbations if isinstance(perturbations, Perturbations) else Perturbations.from_dict(perturbations)
    poses = [int(s) for s in stable_poses]
    names = list(variants)
    if not poses:
        raise InputError(None, "the object has no stable pose", key="stable_poses")
    if not names:
        raise InputError(None, "no weight variant to simulate", key="variants")
    ks = list(range(pert.samples)) if draws is None else [int(k) for k in draws]
    rows = [row for gid in grasp_ids for row in trial_rows(gid, poses, variants, pert, seed, ks)]
    plan = pd.DataFrame(rows, columns=list(PLAN_COLUMNS))
    return plan.astype({"grasp_id": object, "weight_variant": object, "trial": np.int64, "stable_pose": np.int64,
                        "noise_draw": np.int64, "gravity_tilt_deg": np.float64, "friction": np.float64,
                        "nominal": bool, **{c: np.float64 for c in NOISE_COLUMNS}})
