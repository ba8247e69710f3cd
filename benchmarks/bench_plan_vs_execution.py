"""Does the physics carry out the planned grasp? Nominal executions under each hold.

For the first ``--candidates`` candidates of each hand x object pair of the default
study (``results/{hand}/{object}/candidates.parquet``: run the study's candidates
first), one nominal execution per feasible stable pose (no pose noise, first weight
variant), with the default protocol and each ``--grip-travel`` (degrees and mm;
``inf`` = velocity control with a force cap, unbounded travel). Reports per hold and
hand: no hand contact at the lift, realised contacts on the planned links within 5 mm
(:func:`graspqm.realised.compare_to_plan`), the object's shift while closing, and the
stable share. docs/simulation.md ("The hold") quotes the table.

Usage::

    .venv/bin/python benchmarks/bench_plan_vs_execution.py [--candidates 80] [--grip-travel inf 3 8]
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from graspqm.hands import load_hand  # noqa: E402
from graspqm.objects import load_object  # noqa: E402
from graspqm.realised import compare_to_plan  # noqa: E402
from graspqm.tables import markdown_table  # noqa: E402
from graspqm.simulation import run_shard  # noqa: E402

PAIRS = [("barrett", "bottle_050"), ("barrett", "toaster_001"), ("sdh", "camera_015"), ("sdh", "bowl_022")]
#: The nominal draw alone: one draw per (stable pose, variant), no redraws, the untilted hold (the
#: perturbations' defaults are the study's: redraws to 8 votes, up to 48 draws, tilts 0, 45, 90).
NOMINAL_ONLY = {"pose_noise": {"samples": 1}, "nominal_first": True, "min_votes": 1, "max_draws": 0,
                "gravity_tilts_deg": [0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--candidates", type=int, default=80)
    ap.add_argument("--grip-travel", nargs="+", default=["inf", "3", "8"])
    ap.add_argument("--results", type=Path, default=REPO / "results")
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks/results/plan_vs_execution.md")
    args = ap.parse_args(argv)
    cfg = yaml.safe_load((REPO / "config/config.yaml").read_text())
    rows = []
    for travel in args.grip_travel:
        protocol = {**cfg["simulation"]["protocol"], "grip_travel_deg": float(travel), "grip_travel_mm": float(travel)}
        for hand_name, obj_name in PAIRS:
            path = args.results / hand_name / obj_name / "candidates.parquet"
            if not path.is_file():
                raise SystemExit(f"{path}: missing; run the study's candidates first (snakemake --cores 2 {path})")
            cands = pd.read_parquet(path)
            cands = cands[cands["candidate"] < args.candidates]
            variant = cfg["hands"][hand_name]["objects"][obj_name][0]
            t0 = time.perf_counter()
            ex = run_shard(cands, load_object(args.results / "objects" / obj_name),
                           load_hand(REPO / cfg["hands"][hand_name]["sidecar"]), [variant], 0, 1, protocol,
                           NOMINAL_ONLY, cfg["seed"])
            ok = ex[ex["outcome"] != "excluded"]
            cmp = compare_to_plan(ok, cands)
            rows.append({"grip_travel": travel, "hand": hand_name, "object": obj_name, "executions": len(ok),
                         "no contact at lift": (ok["contacts_at_lift"] == 0).mean(),
                         "same links": cmp["same_links"].mean(), "follow the plan (5 mm)": cmp["follows_plan"].mean(),
                         "median offset (mm)": cmp["max_offset_mm"].median(),
                         "closing shift median (mm)": ok["closing_shift_mm"].median(),
                         "stable": (ok["outcome"] == "stable").mean(), "seconds": time.perf_counter() - t0})
            print(rows[-1], flush=True)
    df = pd.DataFrame(rows)
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    head = (f"Nominal executions of the first {args.candidates} candidates per pair, one per feasible stable pose; "
            f"commit {commit}, {platform.node()} ({platform.processor() or platform.machine()}), "
            f"`benchmarks/bench_plan_vs_execution.py --candidates {args.candidates} --grip-travel "
            f"{' '.join(args.grip_travel)}`\n\n")
    numeric = df.select_dtypes(include=[np.number]).columns
    df[numeric] = df[numeric].round(3)
    args.out.write_text(head + markdown_table(df) + "\n")
    df.to_csv(args.out.with_suffix(".csv"), index=False)
    print(args.out.read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
