"""Where the physics rests each object against where the planner put its table.

The planner closes the fingers against the table of the candidate's stable pose: the plane
``z = 0`` of ``properties.json``'s transform (object -> table), touching the *mesh*. The
physics settles the object's *convex parts* from that transform (``World.rest``) and places
the hand relative to the settled object, so a finger near the table sees the table where
the settled pose puts it. This measures the difference per object, stable pose and weight
variant, in the object frame:

- ``table_offset_mm``: how much farther the table lies from the object in the physics than
  in the plan, at the mesh's lowest point of the planned pose (positive: the object rests
  higher, on parts that stand out of the mesh; negative: it sinks in, or tilts onto it);
- ``tilt_deg``: the angle between the planned and the settled up direction;
- ``parts_below_mm``: the lowest convex-part vertex below the table once settled (the
  contact's penetration);
- ``mesh_gap_mm``: the settled mesh's lowest point above the table.

Usage::

    .venv/bin/python benchmarks/rest_offsets.py results [--hand config/hands/barrett/hand.yaml] [--out benchmarks/results/rest_offsets.md] [--commit C]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO / "src"))

from bench_simulation import git_commit, machine, markdown  # noqa: E402
from graspqm.hands import load_hand  # noqa: E402
from graspqm.objects import load_object  # noqa: E402
from graspqm.simulation import Protocol, World  # noqa: E402
from graspqm.transforms import pose_matrix  # noqa: E402


def offsets(obj, hand, protocol: Protocol) -> list[dict]:
    """One row per stable pose and weight variant of ``obj``."""
    props = obj.properties
    V = np.asarray(obj.mesh.vertices, dtype=float)
    P = np.vstack([np.asarray(part.vertices, dtype=float) for part in obj.convex_parts])
    rows = []
    with World(obj, hand, protocol, list(props.variants)) as w:
        for sp in props.stable_poses:
            T = np.asarray(sp.transform, dtype=float)
            low = int(np.argmin(V @ T[:3, :3].T[:, 2] + T[2, 3]))  # the mesh's lowest vertex as planned
            planned_up = T[:3, :3].T @ [0.0, 0.0, 1.0]  # table normal in the object frame
            for variant in props.variants:
                rest = w.rest(sp.id, variant)
                S = pose_matrix(Rotation.from_quat(rest.obj_orn).as_matrix(), np.asarray(rest.obj_pos))
                z = lambda X: X @ S[:3, :3].T[:, 2] + S[2, 3]  # noqa: E731  (heights over the table, settled)
                settled_up = S[:3, :3].T @ [0.0, 0.0, 1.0]
                rows.append({"object": props.name, "stable_pose": sp.id, "variant": variant, "ok": rest.ok, "reason": rest.reason,
                             "table_offset_mm": 1000 * (float(z(V[low:low + 1])[0]) - 0.0),
                             "tilt_deg": float(np.degrees(np.arccos(np.clip(planned_up @ settled_up, -1, 1)))),
                             "parts_below_mm": -1000 * float(z(P).min()),
                             "mesh_gap_mm": 1000 * float(z(V).min())})
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("results", help="a study's results/ folder (its objects/)")
    ap.add_argument("--hand", default=str(REPO / "config/hands/barrett/hand.yaml"),
                    help="any hand: it stays parked while the object settles")
    ap.add_argument("--out", default=str(REPO / "benchmarks/results/rest_offsets.md"))
    ap.add_argument("--commit", default=None, help="the commit the study ran at (default HEAD)")
    args = ap.parse_args()
    hand = load_hand(args.hand)
    protocol = Protocol()
    rows = []
    for d in sorted(Path(args.results, "objects").iterdir()):
        if (d / "properties.json").is_file():
            rows += offsets(load_object(d), hand, protocol)
    df = pd.DataFrame(rows)
    by = df.groupby("object").agg(poses=("stable_pose", "nunique"), settled=("ok", "mean"),
                                  table_offset_mm_min=("table_offset_mm", "min"),
                                  table_offset_mm_median=("table_offset_mm", "median"),
                                  table_offset_mm_max=("table_offset_mm", "max"),
                                  tilt_deg_max=("tilt_deg", "max"), parts_below_mm_max=("parts_below_mm", "max"),
                                  mesh_gap_mm_median=("mesh_gap_mm", "median")).reset_index()
    commit = args.commit or git_commit()[0]
    text = "\n".join([
        "# The table in the plan and in the physics", "",
        f"`{' '.join(['.venv/bin/python', 'benchmarks/rest_offsets.py'] + sys.argv[1:])}` (objects of the study of "
        f"commit {commit}); machine {machine()}; protocol defaults ({protocol.solver_iterations} solver iterations, "
        f"settled {protocol.settle_seconds} s). `table_offset_mm`: the planned pose's lowest mesh point over the "
        "physics table once settled (positive: the physics table lies farther from the object than the plan's); "
        "`tilt_deg`: planned against settled up direction; `parts_below_mm`: deepest convex-part vertex under the "
        "table; `mesh_gap_mm`: the settled mesh's lowest point over the table.", "",
        "## Per object", "", markdown(by), "",
        "## Per stable pose and variant", "", markdown(df), "",
        "*Generated by `benchmarks/rest_offsets.py`.*", ""])
    out = Path(args.out)
    out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
