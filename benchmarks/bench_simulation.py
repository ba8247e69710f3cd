"""Simulation throughput: executions per hour per core, early exit on and off.

On real candidates (graspqm.candidates on the bundled stand-in objects, the study's
weight variants) this runs one shard per hand x object twice, with the default
protocol and ``early_exit`` on and off, and reports

- executions per hour per core (CPU time of this single-threaded process, so other
  jobs on the machine do not count against it; wall-clock figures beside it);
- the agreement of outcome and failure mode between early exit on and off;
- the overhead ratio: shard wall time / wall time inside ``stepSimulation``.

Targets (issue 5): overhead <= 1.10; >= 40,000 executions/hour/core with early exit on.

Usage::

    .venv/bin/python benchmarks/bench_simulation.py [--candidates 30] [--samples 2] [--out benchmarks/results/simulation.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from graspqm.candidates import sample_candidates  # noqa: E402
from graspqm.hands import load_hand  # noqa: E402
from graspqm.objects import load_object  # noqa: E402
from graspqm.stages.objects import run_prepare_object  # noqa: E402
from graspqm.simulation import Protocol, run_shard  # noqa: E402

#: hand x object pairs of the study (and the parallel jaw of the tiny config)
PAIRS = [("barrett", "bottle_050"), ("barrett", "toaster_001"), ("sdh", "bottle_047"), ("sdh", "jar_002"),
         ("parallel_jaw", "lemon_003"), ("parallel_jaw", "bottle_047")]


def prepare(workdir: Path, config: dict, name: str):
    out = workdir / "objects" / name
    if not (out / "properties.json").is_file():
        entry = config["objects"][name]
        prep = config.get("object_prep", {})
        run_prepare_object(REPO / entry["mesh"], out, name=name, scale=entry.get("scale", 1.0),
                           variants=entry["variants"], friction=entry.get("friction", 0.5),
                           stable_pose_floor=prep.get("stable_pose_floor", 0.05),
                           max_stable_poses=prep.get("max_stable_poses", 4), convex=prep.get("convex"),
                           cache_dir=workdir / "convex_cache")
    return load_object(out)


def markdown(df: pd.DataFrame, index: bool = False) -> str:
    """A GitHub markdown table (no tabulate dependency)."""
    if index:
        df = df.reset_index()
    cells = [[f"{v:.4g}" if isinstance(v, float) else str(v) for v in row] for row in df.itertuples(index=False)]
    head = "| " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    return "\n".join([head, rule] + ["| " + " | ".join(r) + " |" for r in cells])


def variants_of(config: dict, hand: str, obj: str) -> list[str]:
    return list(config["hands"].get(hand, {}).get("objects", {}).get(obj) or list(config["objects"][obj]["variants"]))[:2]


def run(args) -> str:
    config = yaml.safe_load((REPO / "config/config.yaml").read_text())
    workdir = Path(args.workdir or tempfile.mkdtemp(prefix="bench_sim_"))
    load0 = os.getloadavg()
    records, agreement = [], []
    for hand_name, obj_name in PAIRS:
        hand = load_hand(REPO / f"config/hands/{hand_name}/hand.yaml")
        obj = prepare(workdir, config, obj_name)
        cands, _ = sample_candidates(hand, obj, n_accepted=args.candidates, seed=config["seed"])
        variants = variants_of(config, hand_name, obj_name)
        by_mode = {}
        for early in (True, False):
            t0, c0 = time.perf_counter(), time.process_time()
            df = run_shard(cands, obj, hand, variants, 0, 1, {"early_exit": early},
                           {"pose_noise": {"samples": args.samples}}, config["seed"])
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            phys = df[df["steps"] > 0]
            by_mode[early] = df
            records.append({
                "hand": hand_name, "object": obj_name, "early_exit": early, "candidates": len(cands),
                "executions": len(df), "with_physics": len(phys),
                "stable": int((df["outcome"] == "stable").sum()), "unstable": int((df["outcome"] == "unstable").sum()),
                "excluded": int((df["outcome"] == "excluded").sum()),
                "cpu_s": cpu, "wall_s": wall, "step_s": float(df["step_seconds"].sum()),
                "steps": int(df["steps"].sum()),
            })
            print(records[-1], flush=True)
        m = by_mode[True].merge(by_mode[False], on=["grasp_id", "trial"], suffixes=("_on", "_off"))
        agreement.append({"hand": hand_name, "object": obj_name, "executions": len(m),
                          "same_outcome": int((m["outcome_on"] == m["outcome_off"]).sum()),
                          "same_failure_mode": int((m["failure_mode_on"] == m["failure_mode_off"]).sum())})
    load1 = os.getloadavg()
    rec = pd.DataFrame(records)
    rec["exec_per_h_core"] = rec["executions"] / rec["cpu_s"] * 3600
    rec["physics_exec_per_h_core"] = rec["with_physics"] / rec["cpu_s"] * 3600
    rec["exec_per_h_wall"] = rec["executions"] / rec["wall_s"] * 3600
    rec["us_per_step"] = rec["step_s"] / rec["steps"] * 1e6
    rec["overhead"] = rec["wall_s"] / rec["step_s"]
    tot = rec.groupby("early_exit")[["executions", "with_physics", "cpu_s", "wall_s", "step_s", "steps"]].sum()
    tot["exec_per_h_core"] = tot["executions"] / tot["cpu_s"] * 3600
    tot["physics_exec_per_h_core"] = tot["with_physics"] / tot["cpu_s"] * 3600
    tot["overhead"] = tot["wall_s"] / tot["step_s"]
    agr = pd.DataFrame(agreement)

    pr = Protocol()
    lines = [
        "# Simulation benchmark",
        "",
        f"`{' '.join(['.venv/bin/python', 'benchmarks/bench_simulation.py'] + sys.argv[1:])}`",
        "",
        f"Machine: {os.cpu_count()} cores, {platform.platform()}, Python {platform.python_version()}; "
        f"load average {load0[0]:.2f} at the start, {load1[0]:.2f} at the end (other jobs share the cores: "
        "per-core figures use this process's CPU time).",
        f"Protocol: the default ({pr.time_step_hz:.0f} Hz, {pr.solver_iterations} solver iterations, controller every "
        f"{pr.control_every} steps, lift {pr.lift_height} m at {pr.lift_speed} m/s, hold {pr.hold_seconds} s); "
        f"{args.samples} pose-noise samples per (stable pose, weight variant); {args.candidates} candidates asked per pair "
        "(the sampler may return fewer).",
        "",
        "## Per hand x object",
        "",
        markdown(rec[["hand", "object", "early_exit", "candidates", "executions", "with_physics", "stable", "unstable", "excluded",
             "exec_per_h_core", "physics_exec_per_h_core", "us_per_step", "overhead"]].round(2)),
        "",
        "## Totals",
        "",
        markdown(tot.round(3), index=True),
        "",
        "## Early exit: agreement with the full protocol",
        "",
        markdown(agr),
        "",
        f"Overall: {agr['same_outcome'].sum()} of {agr['executions'].sum()} executions have the same outcome, "
        f"{agr['same_failure_mode'].sum()} the same failure mode.",
        "",
    ]
    text = "\n".join(lines)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return text


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--candidates", type=int, default=30, help="candidates asked per hand x object")
    ap.add_argument("--samples", type=int, default=2, help="pose-noise samples per (stable pose, variant)")
    ap.add_argument("--workdir", default=None, help="prepared objects are kept here (default: a temp dir)")
    ap.add_argument("--out", default=str(REPO / "benchmarks/results/simulation.md"))
    print(run(ap.parse_args()))


if __name__ == "__main__":
    main()
