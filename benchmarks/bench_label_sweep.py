"""How far do the labels move under +-50 % of the closing's strain (stop) thresholds and of the grip force?

Reruns the simulation of a subset (one hand x object, its first ``--n`` candidates, the
study's own perturbations: draws, tilts, min_votes) five times: as configured, with every
close DOF's ``strain_threshold`` x 0.5 and x 1.5, and with ``grip_scale`` x 0.5 and
x 1.5; labels each run under both exclusion policies and reports the label shares and the
share of clusters whose category differs from the unchanged run under the same policy.

    .venv/bin/python benchmarks/bench_label_sweep.py --results results --hand sdh --object bottle_050 --n 40 \\
        [--configfile config/config.yaml] [--out results/tables/label_sweep.md]

Too few candidates for a classifier: the sweep reports labels only (the Table II
accuracies per policy are in results/tables/label_sensitivity).
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import time
from pathlib import Path

import pandas as pd
import yaml

REPO = Path(__file__).resolve().parents[1]


def scaled_hand(hand, factor: float):
    """The hand with every close DOF's strain threshold times ``factor`` (a DOF without one keeps the default)."""
    h = copy.copy(hand)
    h.dofs = tuple(dataclasses.replace(d, strain_threshold=d.strain_threshold * factor)
                   if d.role == "close" and d.strain_threshold is not None else d for d in hand.dofs)
    return h


def main(argv=None) -> pd.DataFrame:
    from graspqm.hands import load_hand
    from graspqm.labels import CATEGORIES, label_clusters
    from graspqm.objects import load_object
    from graspqm.perturbations import Perturbations
    from graspqm.tables import markdown_table
    from graspqm.simulation.shard import run_shard

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=REPO / "results")
    ap.add_argument("--configfile", type=Path, default=REPO / "config/config.yaml")
    ap.add_argument("--hand", default="sdh")
    ap.add_argument("--object", default="bottle_050")
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--variants", help="comma-separated weight variants (default: the config's for the pair)")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    cfg = yaml.safe_load(args.configfile.read_text())
    sim = cfg.get("simulation", {})
    protocol = dict(sim.get("protocol", {}))
    pert = dict(sim.get("perturbations", {}))
    parsed = Perturbations.from_dict(pert, str(args.configfile))  # the labels count to the shard's own min_votes
    policy = sim.get("exclusion_policy", "paper")
    hand_cfg = cfg["hands"][args.hand]
    side = Path(hand_cfg["sidecar"])
    hand = load_hand(side if side.is_absolute() else REPO / side)
    variants = args.variants.split(",") if args.variants else hand_cfg["objects"][args.object]
    obj = load_object(args.results / "objects" / args.object)
    cands = pd.read_parquet(args.results / args.hand / args.object / "candidates.parquet")
    cands = cands.sort_values("candidate").head(args.n)
    runs = {"as configured": (hand, protocol),
            "strain x 0.5": (scaled_hand(hand, 0.5), protocol),
            "strain x 1.5": (scaled_hand(hand, 1.5), protocol),
            "grip x 0.5": (hand, {**protocol, "grip_scale": 0.5 * protocol.get("grip_scale", 1.0)}),
            "grip x 1.5": (hand, {**protocol, "grip_scale": 1.5 * protocol.get("grip_scale", 1.0)})}
    labels, rows = {}, []
    for name, (h, pr) in runs.items():
        t0 = time.perf_counter()
        ex = run_shard(cands, obj, h, variants, 0, 1, pr, pert, int(cfg.get("seed", 0)), exclusion_policy=policy)
        wall = time.perf_counter() - t0
        n_phys = int((ex["failure_mode"] != "infeasible_pose").sum())
        for pol in ("paper", "outcome"):
            lab = label_clusters(ex, policy=pol, min_votes=parsed.min_votes, settle_fragile=parsed.settle_fragile)
            cat = lab.drop_duplicates("grasp_id").set_index("grasp_id")["category"]
            labels[(name, pol)] = cat
            base = labels.get(("as configured", pol))
            both = cat.index.intersection(base.index) if base is not None else cat.index
            rows.append({"run": name, "policy": pol, "clusters": len(cat),
                         **{c: round(float((cat == c).mean()), 3) if len(cat) else float("nan") for c in CATEGORIES},
                         "changed_vs_configured": round(float((cat[both] != base[both]).mean()), 3)
                         if base is not None and len(both) else float("nan"),
                         "physics_executions": n_phys, "wall_s": round(wall, 1)})
        print(rows[-2], rows[-1], flush=True)
    table = pd.DataFrame(rows)
    md = markdown_table(table)
    subset = (f"Subset: {args.hand} x {args.object} ({', '.join(variants)}), its first {len(cands)} candidates, "
              f"the protocol and perturbations of "
              f"{args.configfile.name} (headline policy {policy}); results from {args.results}.")
    print(subset + "\n\n" + md)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(f"# Labels under +-50 % strain thresholds and grip force\n\n{subset}\n\n{md}\n\n"
                            f"*Generated by `benchmarks/bench_label_sweep.py`.*\n")
        table.to_csv(args.out.with_suffix(".csv"), index=False)
    return table


if __name__ == "__main__":
    main()
