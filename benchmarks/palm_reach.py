"""How often a hand's palm can touch an object above the table: an upper bound on power grasps.

A power grasp needs the palm on the object. Whatever the fingers do, the palm must reach
the object while the hand stays above the table. This measures, per hand x object, the
share of power-family lines (through the centre of mass, approach directions uniform over
those the table leaves free in a stable pose, rolls uniform) on which the palm link alone,
moved in along the line until it first touches the object, clears the table by the
planner's ``table_clearance``. The fingers are left out, so the share is an upper bound on
the lines that can give a power grasp: real fingers only add ways to meet the table.

A second share adds the links on the palm's side that no closing joint moves (the SDH's
finger bases, the Barrett's knuckles), with the hand's preshapes at their lower limits: the
lines on which the palm itself is within ``contact_tol`` of the object when the first of those
links touches it, with all of them above the table. Where the bases stand proud of the palm
(the SDH's by 16.5 mm), only features that fit between them reach the palm.

The first touch is exact for the palm's and the object's meshes: the smaller of the rays
from the palm's vertices along the approach onto the object and the rays from the object's
vertices back onto the palm (two convex or non-convex meshes translating toward each other
first meet at a vertex of one on a face of the other). The palm sinks (or keeps its height)
as it moves in, so the touch is its lowest point on the way.

Usage::

    .venv/bin/python benchmarks/palm_reach.py [RESULTS_DIR] [--lines 2000] [--out FILE.md]
"""

from __future__ import annotations

import argparse
import platform
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import trimesh
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from graspqm.hands import load_hand  # noqa: E402
from graspqm.kinematics import fk  # noqa: E402
from graspqm.objects import load_object  # noqa: E402
from graspqm.planning.families import free_directions, palm_rotations  # noqa: E402
from graspqm.planning.sampler_params import SamplerParams  # noqa: E402
from graspqm.tables import markdown_table  # noqa: E402
from graspqm.tracking import git_commit  # noqa: E402


def first_touch(palm: trimesh.Trimesh, mesh: trimesh.Trimesh, R: np.ndarray, a: np.ndarray,
                start: float) -> np.ndarray:
    """Travel (m) from ``start`` back along each line until the palm (rotated by ``R`` (b, 3, 3),
    moving along ``a`` (b, 3) toward the origin) first touches ``mesh``; inf where it misses."""
    out = np.full(len(R), np.inf)
    pv = np.asarray(palm.vertices)
    ov = np.asarray(mesh.vertices)
    for i in range(len(R)):
        # palm placed at -start * a: its vertices' rays along a onto the object
        P = pv @ R[i].T - start * a[i]
        loc, ray, _ = mesh.ray.intersects_location(P, np.tile(a[i], (len(P), 1)), multiple_hits=False)
        t1 = np.min(np.einsum("ij,j->i", loc - P[ray], a[i])) if len(ray) else np.inf
        # object vertices' rays against the approach onto the palm, in the palm's placed frame
        Q = (ov + start * a[i]) @ R[i]  # object vertices in the palm frame
        d = -a[i] @ R[i]
        loc2, ray2, _ = palm.ray.intersects_location(Q, np.tile(d, (len(Q), 1)), multiple_hits=False)
        t2 = np.min(np.einsum("ij,j->i", loc2 - Q[ray2], d)) if len(ray2) else np.inf
        out[i] = min(t1, t2)
    return out


def palm_side(hand) -> dict[str, trimesh.Trimesh]:
    """The palm and the links no closing DOF moves, as meshes in the palm frame, preshapes at their
    lower limits and the close DOFs open."""
    a = hand.open_dofs()
    q0 = hand.q_from_a(a)
    moved = a.copy()
    for k, d in enumerate(hand.dofs):
        if d.role == "close":
            moved[k] += 0.1 * d.close_direction
    F0, F1 = fk(hand, q0), fk(hand, hand.q_from_a(moved))
    out = {}
    for ln in hand.link_names:
        m = hand.link_meshes(ln)
        if len(m.faces) and np.allclose(F0[ln][0], F1[ln][0], atol=1e-9):
            out[ln] = m.copy().apply_transform(F0[ln][0])
    return out


def pair_row(hand, obj, n_lines: int, seed: int, clearance: float, contact_tol: float) -> dict:
    side = palm_side(hand)
    palm = side[hand.palm_link]
    axis = np.asarray(hand.approach_axis, dtype=float)
    mesh = obj.mesh.copy()
    com = np.asarray(mesh.center_mass)
    mesh.apply_translation(-com)
    rng = np.random.default_rng(seed)
    poses = obj.properties.stable_poses
    start = float(np.linalg.norm(mesh.vertices, axis=1).max() + np.linalg.norm(palm.vertices, axis=1).max() + 0.01)
    touched = clear = palm_first = 0
    per_pose = n_lines // len(poses)
    for sp in poses:
        T = np.asarray(sp.transform)
        up = np.tile(T[2, :3], (per_pose, 1))
        a = free_directions(rng, up)
        R = palm_rotations(a, rng.uniform(0.0, 2 * np.pi, per_pose), axis)
        t = first_touch(palm, mesh, R, a, start)
        hit = np.isfinite(t)
        touched += int(hit.sum())
        others = [first_touch(m, mesh, R, a, start) for ln, m in side.items() if ln != hand.palm_link]
        t_side = np.minimum.reduce([t, *others])
        side_v = np.vstack([m.vertices for m in side.values()])
        for i in np.flatnonzero(hit):
            x = (-start + t[i]) * a[i] + com  # palm origin at the touch, object frame
            h = (palm.vertices @ R[i].T + x) @ T[2, :3] + T[2, 3]
            clear += bool(h.min() >= clearance)
            if t[i] - t_side[i] <= contact_tol:
                xs = (-start + t_side[i]) * a[i] + com
                hs = (side_v @ R[i].T + xs) @ T[2, :3] + T[2, 3]
                palm_first += bool(hs.min() >= clearance)
    n = per_pose * len(poses)
    return {"hand": hand.name, "object": obj.name, "stable_poses": len(poses), "lines": n,
            "palm_touches": touched, "palm_touches_above_the_table": clear,
            "share": round(clear / max(n, 1), 3),
            "palm_side_links": len(side), "palm_in_contact_among_them": palm_first,
            "share_with_palm_side": round(palm_first / max(n, 1), 3)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path, nargs="?", default=REPO / "results")
    ap.add_argument("--config", type=Path, default=REPO / "config/config.yaml")
    ap.add_argument("--lines", type=int, default=2000, help="lines per hand x object (split over the stable poses)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    config = yaml.safe_load(args.config.read_text())
    sp = SamplerParams.from_config(config.get("candidates"))
    clearance, contact_tol = sp.table_clearance, sp.contact_tol
    rows = []
    for h, spec in config["hands"].items():
        hand = load_hand(REPO / spec["sidecar"])
        for o in spec["objects"]:
            rows.append(pair_row(hand, load_object(args.results / "objects" / o), args.lines, args.seed, clearance, contact_tol))
    df = pd.DataFrame(rows)
    commit = (git_commit() or "unknown")[:7]
    text = (f"# Palm reach: lines on which the palm alone touches the object above the table\n\n"
            f"`python benchmarks/palm_reach.py {args.results} --lines {args.lines}` (script at {commit}, "
            f"{platform.node()}); power-family lines through the centre of mass, directions uniform over "
            f"the free half-space of each stable pose, rolls uniform; the palm link alone (an upper bound "
            f"on power grasps), table clearance {clearance * 1e3:g} mm; with the palm-side links (no closing "
            f"joint moves them), the palm within {contact_tol * 1e3:g} mm when the first of them touches.\n\n" + markdown_table(df) + "\n")
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
