"""Per-stage timings of a finished study, from the Snakemake `benchmark:` files.

    .venv/bin/python benchmarks/study_timings.py [WORKDIR] [--out benchmarks/results/study.md]

Reads WORKDIR/results/benchmarks/<rule>/**.tsv (one per job: wall seconds, memory) and
sums them per rule. Summed job seconds over the 2 cores is the stage's wall time when
the stage runs alone; the study's own wall time is what `time snakemake` printed.

A second table says where the simulation's time inside ``stepSimulation`` went, from
every executions table: the planned draws against the redraws for ``min_votes``, and
by what became of the execution (a noisy trial that collided on the approach runs on
for the ``outcome`` exclusion policy: ``excluded, ran on``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd


def elapsed(workdir: Path) -> dict | None:
    """Start, end and the last labelled dataset of the newest Snakemake run in ``workdir`` (its log)."""
    import re
    from datetime import datetime

    logs = sorted((workdir / ".snakemake" / "log").glob("*.snakemake.log"))
    if not logs:
        return None
    log = logs[-1]
    start = datetime.strptime(log.name.split(".")[0], "%Y-%m-%dT%H%M%S")
    stamp, rule_of, finished = None, {}, {}
    rule = None
    for line in log.read_text().splitlines():
        if re.fullmatch(r"\[\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4}\]", line.strip()):
            stamp = datetime.strptime(line.strip()[1:-1], "%a %b %d %H:%M:%S %Y")
        elif m := re.match(r"(?:local)?rule (\w+):", line):
            rule = m.group(1)
        elif m := re.match(r"\s+jobid: (\d+)", line):
            rule_of[m.group(1)] = rule
        elif m := re.match(r"Finished job(?:id:)? (\d+)(?:\.| \(Rule: (\w+)\))", line):  # Snakemake 7 / 8
            finished.setdefault(m.group(2) or rule_of.get(m.group(1)), []).append(stamp)
    if stamp is None:
        return None
    datasets = max(finished.get("build_dataset", [stamp]))
    fmt = lambda t: f"{int(t.total_seconds() // 60)} min {int(t.total_seconds() % 60)} s"  # noqa: E731
    return {"log": log.name, "start": start, "end": stamp, "end_to_end": fmt(stamp - start),
            "to_datasets": fmt(datasets - start), "complete": "Complete log" in log.read_text()
            or "steps (100%) done" in log.read_text()}


def physics_cost(results: Path, samples: int | None = None) -> pd.DataFrame | None:
    """Physics executions and their stepSimulation time by draw kind and by what became of them."""
    files = sorted(results.glob("*/*/executions.parquet"))
    if not files:
        return None
    cols = ["outcome", "final_outcome", "noise_draw", "steps", "step_seconds"]
    ex = pd.concat([pd.read_parquet(f, columns=cols) for f in files], ignore_index=True)
    ex = ex[ex["steps"] > 0]
    if samples is None:
        import yaml

        cfg = yaml.safe_load((Path(__file__).resolve().parents[1] / "config/config.yaml").read_text())
        samples = int(cfg["simulation"]["perturbations"]["pose_noise"]["samples"])
    ran_on = (ex["outcome"] == "excluded") & ex["final_outcome"].isin(["stable", "unstable"])
    became = ex["outcome"].where(~ran_on, "excluded, ran on")
    draw = ex["noise_draw"].lt(samples).map({True: "planned draw", False: "redraw"})
    out = (ex.assign(draw=draw, became=became).groupby(["draw", "became"])
           .agg(executions=("steps", "size"), step_s=("step_seconds", "sum")).reset_index())
    out["share_of_step_s"] = out["step_s"] / out["step_s"].sum()
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("workdir", nargs="?", default=".")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "study.md"))
    ap.add_argument("--cores", type=int, default=2)
    args = ap.parse_args()
    root = Path(args.workdir) / "results" / "benchmarks"
    rows = []
    for rule_dir in sorted(p for p in root.iterdir() if p.is_dir()):
        files = list(rule_dir.rglob("*.tsv"))
        tsv = pd.concat([pd.read_csv(f, sep="\t") for f in files], ignore_index=True)
        rows.append({"rule": rule_dir.name, "jobs": len(files), "job_seconds": tsv["s"].sum(),
                     "max_job_seconds": tsv["s"].max(), "max_rss_mb": tsv["max_rss"].max(),
                     f"seconds_over_{args.cores}_cores": tsv["s"].sum() / args.cores})
    df = pd.DataFrame(rows)
    text = ("# Default study: per-stage timings\n\n"
            f"`python benchmarks/study_timings.py {args.workdir}` (Snakemake benchmark files of each job).\n\n"
            + df.round(1).to_markdown(index=False) + "\n")
    span = elapsed(Path(args.workdir))
    if span is not None:
        text += ("\n## Elapsed\n\n"
                 f"From the Snakemake log `.snakemake/log/{span['log']}` (every job of the run"
                 f"{'' if span['complete'] else '; the run did not finish'}).\n\n"
                 "| run started | ended | end to end | to the labelled datasets |\n|---|---|---|---|\n"
                 f"| {span['start']:%Y-%m-%d %H:%M:%S} | {span['end']:%H:%M:%S} | {span['end_to_end']} | "
                 f"{span['to_datasets']} |\n")
    cost = physics_cost(Path(args.workdir) / "results")
    if cost is not None:
        text += ("\n## Where the physics time went\n\n"
                 "Executions that ran physics, every hand x object; `step_s` is time inside `stepSimulation`.\n\n"
                 + cost.to_markdown(index=False, floatfmt=".3g") + "\n")
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
