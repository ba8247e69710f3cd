"""Where a realised contact lies against its planned point: the force-weighted centroid or the patch.

The physics records one contact per hand link at the lift: the force-weighted centroid of
pybullet's contact points on that link (``realised_points``). ``graspqm.realised.compare_to_plan``
asks whether it lies within 5 mm of the planned contact. On a flat face a link touches over a
patch, and the centroid can sit far from the planned point while the patch covers it. This
re-runs nominal executions (one per feasible stable pose, no pose noise, untilted, the first
weight variant) of the first ``--candidates`` candidates of a finished study's pairs, keeps
pybullet's raw contact points at the lift (wrapping ``World.realised_contacts``), and reports
per pair: the planned contacts on touching links, the patch radius (the farthest raw point
from the centroid), and the share within 5 mm of the centroid and of the nearest raw point.

Usage::

    .venv/bin/python benchmarks/contact_patch.py [RESULTS] [--candidates 25] [--pairs barrett:bottle_050 ...] [--out FILE.md]
"""

from __future__ import annotations

import argparse
import platform
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pybullet as p
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from graspqm.hands import load_hand  # noqa: E402
from graspqm.objects import load_object  # noqa: E402
from graspqm.realised import MATCH_TOL  # noqa: E402
from graspqm.simulation import World, run_shard  # noqa: E402
from graspqm.tables import markdown_table  # noqa: E402
from graspqm.tracking import git_commit  # noqa: E402

#: The nominal draw alone (see bench_plan_vs_execution.py).
NOMINAL_ONLY = {"pose_noise": {"samples": 1}, "nominal_first": True, "min_votes": 1, "max_draws": 0,
                "gravity_tilts_deg": [0]}
PAIRS = ["barrett:bottle_050", "sdh:jar_002", "sdh:camera_015"]
RAW: list[dict] = []  # per execution that reached the lift: link -> raw contact points, object frame
_realised = World.realised_contacts


def _recording(self):
    out = _realised(self)
    pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
    inv_pos, inv_orn = p.invertTransform(*p.multiplyTransforms(pos, orn, *self.mesh_in_com))
    R = np.array(p.getMatrixFromQuaternion(inv_orn)).reshape(3, 3)
    per: dict = {}
    for pt in p.getContactPoints(bodyA=self.body, bodyB=self.hand, physicsClientId=self.client):
        per.setdefault(self.link_name[self.grasp_link[pt[4]]], []).append(R @ np.asarray(pt[5]) + np.asarray(inv_pos))
    RAW.append(per)
    return out


def pair_row(results: Path, cfg: dict, hand: str, obj: str, n: int) -> dict:
    cands = pd.read_parquet(results / hand / obj / "candidates.parquet").head(n)
    variant = list(cfg["hands"][hand]["objects"][obj])[0]
    RAW.clear()
    ex = run_shard(cands, load_object(results / "objects" / obj), load_hand(REPO / cfg["hands"][hand]["sidecar"]),
                   [variant], 0, 1, (cfg.get("simulation") or {}).get("protocol"), NOMINAL_ONLY, cfg["seed"])
    # the executions that reached the lift, in execution order: those realised_contacts ran for
    lifted = ex[(ex["steps"] > 0) & ex["closing_shift_mm"].notna()].reset_index(drop=True)
    if len(lifted) != len(RAW):
        raise SystemExit(f"{hand} x {obj}: {len(RAW)} recorded lifts for {len(lifted)} executions that reached one")
    plan = cands.set_index("grasp_id")
    radius, to_centroid, to_patch = [], [], []
    for r, per in zip(lifted.itertuples(), RAW):
        if r.outcome == "excluded":
            continue
        links = list(plan.at[r.grasp_id, "contact_links"])
        planned = np.asarray(plan.at[r.grasp_id, "contact_points"], dtype=float).reshape(-1, 3)
        r_links = list(r.realised_links)
        r_pts = np.asarray(r.realised_points, dtype=float).reshape(-1, 3)
        for ln, q in zip(links, planned):
            if ln in r_links and ln in per:
                raw, c = np.array(per[ln]), r_pts[r_links.index(ln)]
                radius.append(np.linalg.norm(raw - c, axis=1).max())
                to_centroid.append(np.linalg.norm(c - q))
                to_patch.append(np.linalg.norm(raw - q, axis=1).min())
    radius, to_centroid, to_patch = (1000.0 * np.asarray(x) for x in (radius, to_centroid, to_patch))
    tol = 1000.0 * MATCH_TOL
    return {"hand": hand, "object": obj, "candidates": len(cands), "contacts": len(radius),
            "patch_radius_median_mm": round(float(np.median(radius)), 1),
            "patch_radius_p80_mm": round(float(np.quantile(radius, 0.8)), 1),
            "centroid_offset_median_mm": round(float(np.median(to_centroid)), 1),
            "within_tol_of_centroid": round(float(np.mean(to_centroid <= tol)), 3),
            "within_tol_of_patch": round(float(np.mean(to_patch <= tol)), 3)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path, nargs="?", default=REPO / "results")
    ap.add_argument("--config", type=Path, default=REPO / "config/config.yaml")
    ap.add_argument("--candidates", type=int, default=25)
    ap.add_argument("--pairs", nargs="+", default=PAIRS, help="hand:object")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    cfg = yaml.safe_load(args.config.read_text())
    World.realised_contacts = _recording
    try:
        rows = [pair_row(args.results, cfg, *pair.split(":"), args.candidates) for pair in args.pairs]
    finally:
        World.realised_contacts = _realised
    commit = (git_commit() or "unknown")[:7]
    text = (f"# Realised contacts against the plan: centroid or patch\n\n`python benchmarks/contact_patch.py "
            f"{args.results} --candidates {args.candidates} --pairs {' '.join(args.pairs)}` (commit {commit}, "
            f"{platform.node()}); nominal executions; planned contacts on links that touch at the lift; "
            f"tolerance {1000.0 * MATCH_TOL:g} mm.\n\n" + markdown_table(pd.DataFrame(rows)) + "\n")
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
