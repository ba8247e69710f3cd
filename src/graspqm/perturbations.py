"""The trial plan: which perturbed executions each candidate gets.

Per candidate (docs/simulation.md, "Perturbations"): every stable pose of the object (gravity orientation;
the ones where the candidate is infeasible become excluded executions downstream),
every weight variant of the hand x object pair, and ``samples`` pose-noise draws
on the hand (translation and rotation in the palm frame), optionally with a spread
of the friction coefficient. The first draw may be the nominal grasp (no noise, no
friction spread). Each trial's numbers come from its own random stream,
``graspqm.rng.stream(seed, "simulate", grasp_id, trial)``, so a trial is the same
whichever shard runs it and whatever else runs.

Noise convention: ``noise_dx, noise_dy, noise_dz`` (m) translate the palm along its
own axes; ``noise_rx, noise_ry, noise_rz`` (rad) are a rotation vector in the palm
frame, applied after the translation; each component is drawn from N(0, sigma).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from .errors import InputError
from .rng import stream

NOISE_COLUMNS = ("noise_dx", "noise_dy", "noise_dz", "noise_rx", "noise_ry", "noise_rz")
PLAN_COLUMNS = ("grasp_id", "trial", "stable_pose", "weight_variant", *NOISE_COLUMNS, "friction", "nominal")

#: friction factor bounds: a Gaussian spread never makes friction vanish or explode
_FRICTION_FACTOR = (0.1, 3.0)


@dataclass(frozen=True)
class Perturbations:
    """Perturbation parameters (SI units).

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
    """

    samples: int = 1
    translation_m: float = 0.005
    rotation_rad: float = math.radians(5.0)
    friction_rel_sigma: float = 0.0
    nominal_first: bool = True

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None, source: str | None = None) -> "Perturbations":
        """From the config's ``simulation.perturbations``::

            {pose_noise: {samples: K, translation_m: 0.005, rotation_deg: 5},
             friction_rel_sigma: 0, nominal_first: true}
        """
        d = dict(d or {})
        unknown = set(d) - {"pose_noise", "friction_rel_sigma", "nominal_first"}
        if unknown:
            raise InputError(source, f"unknown keys {sorted(unknown)}; known: pose_noise, friction_rel_sigma, "
                             "nominal_first", key="perturbations")
        noise = dict(d.get("pose_noise") or {})
        unknown = set(noise) - {"samples", "translation_m", "rotation_deg"}
        if unknown:
            raise InputError(source, f"unknown keys {sorted(unknown)}; known: samples, translation_m, rotation_deg",
                             key="perturbations.pose_noise")
        samples = noise.get("samples", cls.samples)
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise InputError(source, f"expected an integer >= 1, got {samples!r}",
                             key="perturbations.pose_noise.samples")
        values = {}
        for key, where, default in (("translation_m", noise, cls.translation_m),
                                    ("rotation_deg", noise, math.degrees(cls.rotation_rad)),
                                    ("friction_rel_sigma", d, cls.friction_rel_sigma)):
            v = where.get(key, default)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise InputError(source, f"expected a non-negative number, got {v!r}", key=f"perturbations.{key}")
            values[key] = float(v)
        nominal = d.get("nominal_first", cls.nominal_first)
        if not isinstance(nominal, bool):
            raise InputError(source, f"expected true or false, got {nominal!r}", key="perturbations.nominal_first")
        return cls(samples, values["translation_m"], math.radians(values["rotation_deg"]),
                   values["friction_rel_sigma"], nominal)


def plan_trials(
    grasp_ids: Sequence[str],
    stable_poses: Sequence[int],
    variants: Mapping[str, float],
    perturbations: Perturbations | Mapping[str, Any] | None,
    seed: int,
) -> pd.DataFrame:
    """Every trial of every candidate, with its perturbation.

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

    Returns
    -------
    DataFrame
        :data:`PLAN_COLUMNS`, one row per trial; ``trial`` = (pose index x n_variants +
        variant index) x samples + sample, 0..n_trials-1 per candidate.
    """
    pert = perturbations if isinstance(perturbations, Perturbations) else Perturbations.from_dict(perturbations)
    poses = [int(s) for s in stable_poses]
    names = list(variants)
    if not poses:
        raise InputError(None, "the object has no stable pose", key="stable_poses")
    if not names:
        raise InputError(None, "no weight variant to simulate", key="variants")
    K = pert.samples
    n_trials = len(poses) * len(names) * K
    trial = np.arange(n_trials)
    sample = trial % K
    pose_col = np.repeat(poses, len(names) * K)
    variant_col = np.tile(np.repeat(names, K), len(poses))
    base_mu = np.array([float(variants[v]) for v in variant_col])
    nominal = (sample == 0) & pert.nominal_first
    sig = np.array([pert.translation_m] * 3 + [pert.rotation_rad] * 3)
    ids = list(grasp_ids)
    n = len(ids)
    draws = np.empty((n * n_trials, 7))
    for i, gid in enumerate(ids):
        for t in range(n_trials):
            # one stream per trial: the same numbers whichever shard, order or K runs it
            draws[i * n_trials + t] = stream(seed, "simulate", gid, int(t)).standard_normal(7)
    noise = draws[:, :6] * sig
    factor = np.clip(1.0 + pert.friction_rel_sigma * draws[:, 6], *_FRICTION_FACTOR)
    nom = np.tile(nominal, n)
    noise[nom] = 0.0
    factor[nom] = 1.0
    plan = pd.DataFrame({
        "grasp_id": np.repeat(np.asarray(ids, dtype=object), n_trials),
        "trial": np.tile(trial, n).astype(np.int64),
        "stable_pose": np.tile(pose_col, n).astype(np.int64),
        "weight_variant": np.tile(variant_col.astype(object), n),
        **{c: noise[:, k] for k, c in enumerate(NOISE_COLUMNS)},
        "friction": np.tile(base_mu, n) * factor,
        "nominal": nom,  # the nominal draw: no pose noise, no friction spread
    })
    return plan[list(PLAN_COLUMNS)]
