"""Fingers the planner left open because of another stable pose's table.

The planner closes a candidate's fingers against the object and, with
``candidates.table_stops_fingers``, against the table of the stable pose its attempt was
drawn for. The candidate is then executed in every stable pose where it is feasible. A
finger stopped by the drawn pose's table (at its open posture already: ``q_final`` equals
``q_open`` on its joints) is not stopped in another pose, where that table is not there:
the physics closes it, and it often reaches the object. The plan's contacts and ``q_final``
then describe a grasp the physics never makes.

From a finished study (candidates, nominal executions, the objects' physics shapes), per
hand x object: candidates with a nominal execution; those with a finger the planner left
at ``q_open``; of those fingers, the share lying within 2 mm of (or under) the table of a
stable pose other than the executed one at ``q_open`` (pybullet distances to the table
plane, the hand placed at the candidate's pose in the settled object's frame); and the
share that touches the object at the lift in the nominal execution; the share whose link
is in the plan's contacts already (a finger touching at the grasp pose does not move:
plan and physics agree), and the share of candidates a table stopped (``table_pose``,
executed in that pose only).

Usage::

    .venv/bin/python benchmarks/frozen_fingers.py [RESULTS_DIR] [--config config/config.yaml] [--out FILE.md]
"""

from __future__ import annotations

import argparse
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
from graspqm.planning.closing_rule import make_rule  # noqa: E402
from graspqm.simulation import Protocol, World  # noqa: E402
from graspqm.tables import markdown_table  # noqa: E402
from graspqm.tracking import git_commit  # noqa: E402

TABLE_TOL = 0.002  # m


def pair_rows(results: Path, config: dict, hand_name: str, obj_name: str) -> dict:
    hand = load_hand(REPO / config["hands"][hand_name]["sidecar"])
    obj = load_object(results / "objects" / obj_name)
    rule = make_rule(hand)
    poses = [sp.id for sp in obj.properties.stable_poses]
    cands = pd.read_parquet(results / hand_name / obj_name / "candidates.parquet").set_index("grasp_id")
    ex = pd.read_parquet(results / hand_name / obj_name / "executions.parquet")
    ex = ex[ex["nominal"] & (ex["outcome"] != "excluded")].drop_duplicates("grasp_id")
    variant = list(config["hands"][hand_name]["objects"][obj_name])[0]
    protocol = Protocol.from_dict((config.get("simulation") or {}).get("protocol"))
    n_frozen_cands = n_fingers = n_other_table = n_touch = n_planned = n_stopped = 0
    with World(obj, hand, protocol, [variant]) as w:
        index = {n: i for i, n in w.link_name.items()}
        for r in ex.itertuples():
            c = cands.loc[r.grasp_id]
            q0, qf = np.asarray(c.q_open, float), np.asarray(c.q_final, float)
            frozen = [f for f in rule.fingers if np.allclose(qf[f.q_index], q0[f.q_index])]
            n_frozen_cands += bool(frozen)
            for f in frozen:
                n_fingers += 1
                n_touch += any(ln in r.realised_links for ln in f.links)
                n_planned += any(ln in c.contact_links for ln in f.links)
                n_stopped += int(getattr(c, "table_pose", -1)) >= 0
                for pid in poses:
                    rest = w.rest(pid, variant)
                    if pid == r.stable_pose or not rest.ok:
                        continue
                    w.start_trial(rest, variant, obj.properties.variants[variant].friction)
                    pos, orn = p.multiplyTransforms(rest.obj_pos, rest.obj_orn, (c.px, c.py, c.pz), (c.qx, c.qy, c.qz, c.qw))
                    w.set_hand_pose(pos, orn, reset=True)
                    w.reset_joints(q0)
                    p.performCollisionDetection(physicsClientId=w.client)
                    d = min((pt[8] for ln in f.links for pt in p.getClosestPoints(
                        w.hand, w.plane, 0.05, linkIndexA=index[ln], physicsClientId=w.client)), default=np.inf)
                    if d <= TABLE_TOL:
                        n_other_table += 1
                        break
    return {"hand": hand_name, "object": obj_name, "candidates": len(ex), "with_a_finger_left_open": n_frozen_cands,
            "share": round(n_frozen_cands / max(len(ex), 1), 3), "fingers_left_open": n_fingers,
            "at_another_poses_table": round(n_other_table / max(n_fingers, 1), 3),
            "touching_the_object_in_physics": round(n_touch / max(n_fingers, 1), 3),
            "in_planned_contact": round(n_planned / max(n_fingers, 1), 3),
            "stopped_by_its_table": round(n_stopped / max(n_fingers, 1), 3)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path, nargs="?", default=REPO / "results")
    ap.add_argument("--config", type=Path, default=REPO / "config/config.yaml")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    config = yaml.safe_load(args.config.read_text())
    rows = [pair_rows(args.results, config, h, o) for h, spec in config["hands"].items() for o in spec["objects"]
            if (args.results / h / o / "executions.parquet").is_file()]
    df = pd.DataFrame(rows)
    commit = (git_commit() or "unknown")[:7]
    table = markdown_table(df) + "\n"
    text = (f"# Fingers left open by another pose's table\n\n`python benchmarks/frozen_fingers.py {args.results}` "
            f"(script at {commit}); nominal executions, one per candidate.\n\n" + table)
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
