"""Shards of executions and their gather.

Candidate ``k`` goes to shard ``k mod n``. A shard builds its pybullet world once
(table, object, hand), settles the object once per (stable pose, weight variant) and
saves that state, then runs every trial of its candidates from a restored state
(:mod:`.world`). The same shard run twice gives the same rows (wall times aside), and
rows do not depend on which other trials ran before them, so the same trial in another
shard count gives the same row; with the rigid object (``rigid_object``) on an object of
many convex parts, only up to chaos (docs/simulation.md, "Between trials").

Draws (docs/simulation.md, "Perturbations"): a candidate is run one *round* at a time,
round k being draw k in every feasible stable pose and weight variant; after at least
``samples`` rounds it stops as soon as its cluster has ``min_votes`` voting executions
under the headline exclusion policy, or at ``max_draws`` rounds (with ``settle_fragile``
also once it has a stable and an unstable vote: it is Fragile whatever follows;
:func:`graspqm.perturbations.enough_votes`). A noisy trial runs on through an approach or
table collision (its final state is the ``outcome`` policy's vote) only in the rounds that
policy still counts: once it has enough votes, the later rounds are drawn for the
headline policy alone and a collision ends the trial (the labels count, per policy,
the rounds up to where it had enough). Whether round k runs, and runs on, depends on
the candidate's own earlier rounds only, so sharding changes nothing.
"""

from __future__ import annotations

import logging
import math
import re
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from ..errors import InputError
from ..io import read_parquet
from ..outcomes import RUN_ON_MODES
from ..perturbations import NOISE_COLUMNS, Perturbations, enough_votes, trial_rows
from .execute import Trial, execute
from .protocol import Protocol, policy_outcome
from .world import World

LOG = logging.getLogger("graspqm.simulation")

#: Columns of the executions table, in order.
EXECUTION_COLUMNS = (
    "grasp_id", "hand", "object", "candidate", "trial", "stable_pose", "weight_variant", "noise_draw",
    "gravity_tilt_deg", *NOISE_COLUMNS, "friction", "nominal", "outcome", "failure_mode", "final_outcome",
    "final_failure_mode", "failure_phase", "last_phase", "closed", "contacts_at_lift",
    "closing_shift_mm", "realised_links", "realised_points", "realised_normals", "realised_q", "lift_height", "object_rise",
    "n_hand_contacts", "touches_table", "sim_seconds", "steps", "step_seconds", "wall_seconds",
)
_DTYPES = {
    "grasp_id": "object", "hand": "object", "object": "object", "candidate": "int64", "trial": "int64",
    "stable_pose": "int64", "weight_variant": "object", "friction": "float64", "outcome": "object",
    "failure_mode": "object", "final_outcome": "object", "final_failure_mode": "object",
    "noise_draw": "int64", "gravity_tilt_deg": "float64", "failure_phase": "object", "last_phase": "object", "closed": "bool",
    "nominal": "bool", "contacts_at_lift": "int64", "closing_shift_mm": "float64", "realised_links": "object",
    "realised_points": "object", "realised_normals": "object", "realised_q": "object",
    "lift_height": "float64", "object_rise": "float64", "n_hand_contacts": "int64", "touches_table": "bool",
    "sim_seconds": "float64", "steps": "int64", "step_seconds": "float64", "wall_seconds": "float64",
    **{c: "float64" for c in NOISE_COLUMNS},
}
#: Columns that measure the machine, not the physics (differ between identical runs).
TIMING_COLUMNS = ("step_seconds", "wall_seconds")

_NEEDED = ("grasp_id", "candidate", "px", "py", "pz", "qx", "qy", "qz", "qw", "standoff", "q_open", "feasible")


def empty_executions() -> pd.DataFrame:
    """An executions table with no rows and the right columns and dtypes."""
    return pd.DataFrame({c: pd.Series(dtype=_DTYPES[c]) for c in EXECUTION_COLUMNS})


def shard_candidates(candidates: pd.DataFrame, shard: int, n_shards: int) -> pd.DataFrame:
    """The candidates of shard ``shard`` of ``n_shards`` (``candidate % n_shards == shard``), in candidate order."""
    if not (isinstance(n_shards, (int, np.integer)) and n_shards >= 1 and 0 <= shard < n_shards):
        raise InputError(None, f"need 0 <= shard < n_shards, got shard {shard!r} of {n_shards!r}", key="shard")
    sel = candidates[candidates["candidate"].to_numpy() % n_shards == shard]
    return sel.sort_values("candidate", kind="stable")


def _check_candidates(candidates: pd.DataFrame, n_poses: int, n_q: int) -> None:
    missing = [c for c in _NEEDED if c not in candidates.columns]
    if missing:
        raise InputError("candidates", f"missing column(s) {missing}", key="columns")
    for row in candidates.itertuples(index=False):
        if len(row.feasible) != n_poses:
            raise InputError("candidates", f"{row.grasp_id}: 'feasible' has {len(row.feasible)} entries, the object "
                             f"has {n_poses} stable poses", key="feasible")
        if len(row.q_open) != n_q:
            raise InputError("candidates", f"{row.grasp_id}: 'q_open' has {len(row.q_open)} values, the hand has "
                             f"{n_q} joints", key="q_open")


def run_shard(
    candidates: pd.DataFrame,
    object_model,
    hand_model,
    variants: Sequence[str],
    shard: int,
    n_shards: int,
    protocol: Protocol | Mapping[str, Any] | None = None,
    perturbations: Perturbations | Mapping[str, Any] | None = None,
    seed: int = 0,
    log: logging.Logger | None = None,
    exclusion_policy: str = "paper",
) -> pd.DataFrame:
    """Execute every trial of one shard's candidates.

    Parameters
    ----------
    candidates : DataFrame
        The candidates table (every candidate of the hand x object; the shard's are picked here).
    object_model : graspqm.objects.ObjectModel
    hand_model : graspqm.hands.HandModel
    variants : sequence of str
        Weight variants of this hand x object pair.
    shard, n_shards : int
    protocol : Protocol or its config dict
    perturbations : Perturbations or its config dict
    seed : int
    log : logging.Logger, optional
        Progress (done/total, executions per second) goes here.
    exclusion_policy : str
        The headline policy (``paper`` or ``outcome``) under which votes are counted
        against ``min_votes``.

    Returns
    -------
    DataFrame
        :data:`EXECUTION_COLUMNS`, one row per trial, by candidate then trial.
        Infeasible (candidate, stable pose) trials are excluded rows
        (``infeasible_pose``) that ran no physics.
    """
    log = log or LOG
    pr = protocol if isinstance(protocol, Protocol) else Protocol.from_dict(protocol)
    pert = perturbations if isinstance(perturbations, Perturbations) else Perturbations.from_dict(perturbations)
    props = object_model.properties
    pose_ids = [sp.id for sp in props.stable_poses]
    _check_candidates(candidates, len(pose_ids), len(hand_model.joint_names))
    mine = shard_candidates(candidates, shard, n_shards)
    variants = list(variants)
    unknown = [v for v in variants if v not in props.variants]
    if unknown:
        raise InputError(None, f"weight variants {unknown} not in {props.name}'s {sorted(props.variants)}",
                         key="variants")
    mu = {v: props.variants[v].friction for v in variants}
    policy_outcome("excluded", "", "excluded", False, exclusion_policy)  # an unknown policy stops here
    lift = pr.lift_height_for(float(np.max(props.extents)))
    log.info("shard %d of %d: %d candidates x %d poses x %d variants, %d-%d draws each (min_votes %d, tilts %s deg), "
             "lift %.2f m", shard, n_shards, len(mine), len(pose_ids), len(variants), pert.samples, pert.draws_cap,
             pert.min_votes, list(pert.gravity_tilts_deg), lift)
    if len(mine) == 0:
        return empty_executions()
    rows = []
    n_phys = n_cut = 0
    t_start = last_log = time.perf_counter()

    def row_of(c, tr, res):
        return {"grasp_id": tr.grasp_id, "hand": hand_model.name, "object": props.name,
                "candidate": int(c.candidate), "trial": int(tr.trial), "stable_pose": int(tr.stable_pose),
                "weight_variant": tr.weight_variant, "noise_draw": int(tr.noise_draw),
                "gravity_tilt_deg": float(tr.gravity_tilt_deg), **{n: getattr(tr, n) for n in NOISE_COLUMNS},
                "friction": float(tr.friction), "nominal": bool(tr.nominal), "lift_height": lift, **res}

    with World(object_model, hand_model, pr, variants) as world:
        for ci, c in enumerate(mine.itertuples(index=False)):
            feasible = {pid: bool(f) for pid, f in zip(pose_ids, c.feasible)}
            # infeasible poses: the planned draws as excluded rows, no physics
            for tr in trial_rows(c.grasp_id, pose_ids, mu, pert, seed, range(pert.samples)):
                if not feasible[tr.stable_pose]:
                    rows.append(row_of(c, tr, _infeasible(c)))
            if not any(feasible.values()):
                continue
            stable = unstable = 0  # the headline policy's votes: when to stop drawing
            o_stable = o_unstable = 0  # the outcome policy's: while to run noisy trials on through a collision
            for k in range(pert.draws_cap):
                # a round the outcome policy no longer counts (it had its votes before it) needs no run-on
                run_on = not bool(enough_votes(pert, k, o_stable + o_unstable, o_stable, o_unstable))
                for tr in trial_rows(c.grasp_id, pose_ids, mu, pert, seed, [k]):
                    if not feasible[tr.stable_pose]:
                        continue
                    noise = np.array([getattr(tr, n) for n in NOISE_COLUMNS])
                    trial = Trial(np.array([c.px, c.py, c.pz]), np.array([c.qx, c.qy, c.qz, c.qw]),
                                  float(c.standoff), np.asarray(c.q_open, dtype=float), int(tr.stable_pose),
                                  tr.weight_variant, noise, float(tr.friction), math.radians(tr.gravity_tilt_deg),
                                  bool(tr.nominal), run_on)
                    res = execute(world, trial, lift)
                    n_phys += 1
                    n_cut += not run_on and res["failure_mode"] in RUN_ON_MODES and not tr.nominal
                    rows.append(row_of(c, tr, res))
                    vote = policy_outcome(res["outcome"], res["failure_mode"], res["final_outcome"], tr.nominal,
                                          exclusion_policy)
                    stable += vote == "stable"
                    unstable += vote == "unstable"
                    o_vote = policy_outcome(res["outcome"], res["failure_mode"], res["final_outcome"], tr.nominal,
                                            "outcome")
                    o_stable += o_vote == "stable"
                    o_unstable += o_vote == "unstable"
                if enough_votes(pert, k + 1, stable + unstable, stable, unstable):
                    break  # enough votes, or (settle_fragile) Fragile whatever the next draws give
            now = time.perf_counter()
            if now - last_log >= 30.0 or ci + 1 == len(mine):
                last_log = now
                log.info("shard %d of %d: %d/%d candidates, %d physics executions, %.1f executions/s, %.0f s",
                         shard, n_shards, ci + 1, len(mine), n_phys, n_phys / max(now - t_start, 1e-9),
                         now - t_start)
        step_s, n_steps = world.step_seconds, world.n_steps
    wall = time.perf_counter() - t_start
    out = pd.DataFrame(rows)[list(EXECUTION_COLUMNS)].astype(_DTYPES)
    out = out.sort_values(["candidate", "trial"], kind="stable").reset_index(drop=True)
    counts = out["outcome"].value_counts().to_dict()
    log.info("shard %d of %d: %d noisy trials stopped at their collision, not run on (the outcome policy had its "
             "votes)", shard, n_shards, n_cut)
    log.info("shard %d of %d done: %s; %d physics steps in %.1f s of stepSimulation, %.1f s wall (overhead %.2f)",
             shard, n_shards, counts, n_steps, step_s, wall, wall / step_s if step_s > 0 else float("nan"))
    return out


def _infeasible(c) -> dict:
    """The row fields of a trial in a pose where the candidate is infeasible (no physics)."""
    return {"outcome": "excluded", "failure_mode": "infeasible_pose", "final_outcome": "excluded",
            "final_failure_mode": "infeasible_pose", "failure_phase": "plan",
            "last_phase": "plan", "closed": False, "contacts_at_lift": 0, "closing_shift_mm": float("nan"),
            "realised_links": [], "realised_points": [], "realised_normals": [],
            "realised_q": np.asarray(c.q_open, dtype=float).tolist(), "object_rise": 0.0,
            "n_hand_contacts": 0, "touches_table": True, "steps": 0, "sim_seconds": 0.0, "step_seconds": 0.0,
            "wall_seconds": 0.0}


_SHARD_NAME = re.compile(r"(\d+)-of-(\d+)$")


def gather(shard_files: Sequence[str | Path | pd.DataFrame], candidates: pd.DataFrame | None = None) -> pd.DataFrame:
    """Concatenate shard tables, checking that nothing is missing.

    Parameters
    ----------
    shard_files : sequence of path or DataFrame
        Shard Parquet files named ``{k}-of-{n}.parquet`` (or DataFrames, taken as
        shards 0..n-1 in order).
    candidates : DataFrame, optional
        The candidates table: when given, every candidate must have executions, in
        the shard ``candidate % n`` names.

    Returns
    -------
    DataFrame
        Every row, sorted by candidate and trial.

    Raises
    ------
    InputError
        A shard of 0..n-1 is missing, the files disagree on n, a file lacks columns,
        or candidates have no executions (the message names them and their shard).
    """
    n = None
    frames, seen = [], {}
    for i, f in enumerate(shard_files):
        if isinstance(f, pd.DataFrame):
            k, nn, df, name = i, len(shard_files), f, f"shard {i}"
        else:
            path = Path(f)
            m = _SHARD_NAME.search(path.stem)
            if not m:
                raise InputError(path, "shard file name must end in '{k}-of-{n}.parquet'")
            k, nn = int(m.group(1)), int(m.group(2))
            df, name = read_parquet(path), str(path)
        if n is None:
            n = nn
        elif nn != n:
            raise InputError(name, f"file is a shard of {nn}, another one of {n}", key="n_shards")
        missing_cols = [c for c in ("grasp_id", "candidate", "trial", "outcome") if c not in df.columns]
        if missing_cols:
            raise InputError(name, f"missing column(s) {missing_cols}", key="columns")
        if k in seen:
            raise InputError(name, f"shard {k} given twice (also {seen[k]})", key="shard")
        seen[k] = name
        frames.append(df)
    if n is None:
        raise InputError(None, "no shard files given", key="shards")
    absent = sorted(set(range(n)) - set(seen))
    if absent:
        raise InputError(None, f"shards {absent} of {n} are missing", key="shards")
    out = pd.concat(frames, ignore_index=True) if frames else empty_executions()
    if candidates is not None and len(candidates):
        have = set(out["grasp_id"])
        lost = candidates.loc[~candidates["grasp_id"].isin(have), ["grasp_id", "candidate"]]
        if len(lost):
            by_shard: dict[int, list[str]] = {}
            for gid, cand in lost.itertuples(index=False):
                by_shard.setdefault(int(cand) % n, []).append(gid)
            detail = "; ".join(f"shard {k} ({seen[k]}): {', '.join(v[:5])}{' ...' if len(v) > 5 else ''}"
                               for k, v in sorted(by_shard.items()))
            raise InputError(None, f"{len(lost)} candidates have no executions: {detail}", key="grasp_id")
    if out.duplicated(["grasp_id", "trial"]).any():
        dup = out.loc[out.duplicated(["grasp_id", "trial"]), "grasp_id"].iloc[0]
        raise InputError(None, f"duplicate executions, e.g. of {dup}", key="trial")
    return out.sort_values(["candidate", "trial"], kind="stable").reset_index(drop=True)
