"""Cluster sizes for the heavy rules, from the Snakemake `benchmark:` files of a finished run.

    .venv/bin/python benchmarks/suggest_resources.py [WORKDIR] [--out benchmarks/results/resources.md]

Reads WORKDIR/results/benchmarks/<rule>/**.tsv (one per job: wall seconds `s`, peak RSS
`max_rss` in MB) and writes, per rule, the jobs, the longest job, the largest RSS and the
suggested `resources:` of workflow/rules/common.smk (RESOURCES): mem_mb = 1.5 x the largest
RSS rounded up to 256 MB (at least 512), runtime = 3 x the longest job in minutes (at least
10). For simulate_shard it also divides each shard's seconds by its rows (the shard files
next to the benchmarks) and reports the largest seconds per execution, which sizes a
shard's runtime with its executions (SHARD_SECONDS_PER_EXECUTION); and the core-hours
per 1,000 executions of the run (all shard seconds over all executions).
"""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

import pandas as pd


def suggest(workdir: Path) -> tuple[pd.DataFrame, dict]:
    """(one row per rule, simulation figures) from ``workdir``'s benchmark files."""
    root = workdir / "results" / "benchmarks"
    rows = []
    for rule_dir in sorted(p for p in root.iterdir() if p.is_dir()):
        files = sorted(rule_dir.rglob("*.tsv"))
        tsv = pd.concat([pd.read_csv(f, sep="\t") for f in files], ignore_index=True)
        max_s, max_rss = float(tsv["s"].max()), float(tsv["max_rss"].max())
        rows.append({"rule": rule_dir.name, "jobs": len(files), "job_seconds": tsv["s"].sum(),
                     "max_job_seconds": max_s, "max_rss_mb": max_rss,
                     "mem_mb": max(512, 256 * math.ceil(1.5 * max_rss / 256)),
                     "runtime_min": max(10, math.ceil(3 * max_s / 60))})
    sim = {}
    shard_files = sorted((root / "simulate_shard").rglob("*.tsv")) if (root / "simulate_shard").is_dir() else []
    per_exec, seconds, executions = [], 0.0, 0
    for f in shard_files:
        hand, obj = f.parent.parent.name, f.parent.name
        shard = workdir / "results" / hand / obj / "executions" / f.name.replace(".tsv", ".parquet")
        if not re.fullmatch(r"\d+-of-\d+\.tsv", f.name) or not shard.exists():
            continue
        n = len(pd.read_parquet(shard, columns=["grasp_id"]))
        s = float(pd.read_csv(f, sep="\t")["s"].iloc[-1])
        seconds, executions = seconds + s, executions + n
        if n:
            per_exec.append(s / n)
    if executions:
        sim = {"shards": len(per_exec), "executions": executions, "shard_seconds": seconds,
               "max_seconds_per_execution": max(per_exec),
               "core_hours_per_1000_executions": seconds / 3600 / executions * 1000}
    return pd.DataFrame(rows), sim


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("workdir", nargs="?", default=".")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "resources.md"))
    args = ap.parse_args()
    df, sim = suggest(Path(args.workdir))
    text = ("# Suggested cluster resources\n\n"
            f"`python benchmarks/suggest_resources.py {args.workdir}` (Snakemake benchmark files of each job).\n\n"
            + df.round(2).to_markdown(index=False) + "\n")
    if sim:
        text += ("\nsimulate_shard: " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                                                  for k, v in sim.items()) + "\n")
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
