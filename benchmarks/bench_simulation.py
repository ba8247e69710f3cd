"""Simulation throughput and what its shortcuts change, on the current candidate stream.

For each hand x object of a set, candidates are planned as the study plans them (the
config's ``candidates`` section and the hand's overrides, fewer of them) and one shard
of them is executed under the config's protocol and perturbations (votes to
``min_votes``, gravity tilts), in four runs:

- ``default``: the protocol as configured (early exit, the clear part of the approach skipped);
- ``no early exit``: every phase to its end, to check that early exit changes no
  outcome and no failure mode;
- ``approach stepped``: ``approach_clearance_mm: 0``, every approach step simulated;
- ``approach stepped, moved 1 um``: the same with every grasp moved 1 um along x, the
  chaos baseline: how many outcomes flip for a change no one could measure.

Reported: physics executions per hour per core (CPU time of this single-threaded
process, so other jobs on the machine do not count against it), microseconds per
``stepSimulation``, the in-process overhead (the shard's time / its time inside
``stepSimulation``, both wall clock), steps and step cost per protocol phase, and the agreements.
``--study DIR`` adds the job-level overhead of a finished study's shard jobs
(Snakemake benchmark wall time / the shard's time inside ``stepSimulation``).

Targets (docs/simulation.md, "Speed"): >= 60,000 physics executions/h/core on the
study set, >= 40,000 on the real-mesh set; overhead <= 1.08 in process, <= 1.15 per job;
early exit changes 0 outcomes and 0 failure modes.

Usage::

    .venv/bin/python benchmarks/bench_simulation.py [--set study|real] [--candidates 30] [--study results] [--runs default ...]
"""

from __future__ import annotations

import argparse
import os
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

from graspqm.planning.candidates import sample_candidates  # noqa: E402
from graspqm.planning.sampler_params import SamplerParams  # noqa: E402
from graspqm.configcheck import config_path  # noqa: E402
from graspqm.hands import load_hand  # noqa: E402
from graspqm.labels import cluster_votes, label_clusters  # noqa: E402
from graspqm.objects import load_object  # noqa: E402
from graspqm.outcomes import PHASES as PROTOCOL_PHASES  # noqa: E402
from graspqm.stages.objects import run_prepare_object  # noqa: E402
from graspqm.simulation import Protocol, World  # noqa: E402
from graspqm.simulation.shard import run_shard  # noqa: E402

#: (config file, hand x object pairs): the study's hands on its objects (and the jaw of the tiny
#: config); the real meshes of config/real_objects.yaml
SETS = {
    "study": ("config/config.yaml", [("barrett", "bottle_050"), ("barrett", "toaster_001"), ("sdh", "bottle_047"),
                                     ("sdh", "jar_002"), ("sdh", "bowl_022"), ("parallel_jaw", "lemon_003")]),
    "real": ("config/real_objects.yaml", [("barrett", "bunny"), ("barrett", "duck"), ("sdh", "mug"),
                                          ("sdh", "soccerball"), ("parallel_jaw", "duck"), ("parallel_jaw", "bunny")]),
}
RUNS = {
    "default": ({}, 0.0),
    "no early exit": ({"early_exit": False}, 0.0),
    "approach stepped": ({"approach_clearance_mm": 0.0}, 0.0),
    "approach stepped, moved 1 um": ({"approach_clearance_mm": 0.0}, 1e-6),
}
PHASES = ("", *PROTOCOL_PHASES)  # "": settling the stable poses, once per shard


def markdown(df: pd.DataFrame) -> str:
    """A GitHub markdown table (no tabulate dependency)."""
    def cell(v):
        if isinstance(v, (float, np.floating)):
            return f"{v:,.0f}" if abs(v) >= 1000 else f"{v:.3g}"
        return str(v)
    head = "| " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "|".join("---:" if pd.api.types.is_numeric_dtype(df[c]) else "---" for c in df.columns) + "|"
    return "\n".join([head, rule] + ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)])


def machine() -> str:
    model = ""
    try:
        model = next(ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                     if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{platform.machine()} {model} x{os.cpu_count()}, CPython {platform.python_version()}"


def git_commit() -> tuple[str, bool]:
    """The repository's short HEAD and whether tracked files differ from it (stamped on every result)."""
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()
    return commit, bool(dirty)


def write_results(text: str, rec: pd.DataFrame, commit: str, out: Path) -> None:
    """The Markdown report at ``out`` and its per-pair rows beside it as CSV, stamped with the commit."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    rec.assign(commit=commit).to_csv(out.with_suffix(".csv"), index=False)


def prepare(config: dict, name: str, workdir: Path):
    out = workdir / "objects" / name
    if not (out / "properties.json").is_file():
        entry = config["objects"][name]
        prep = config.get("object_prep", {})
        run_prepare_object(config_path(entry["mesh"], REPO), out, name=name, scale=entry.get("scale", 1.0),
                           variants=entry["variants"], friction=entry.get("friction", 0.5),
                           stable_pose_floor=prep.get("stable_pose_floor", 0.05),
                           max_stable_poses=prep.get("max_stable_poses", 4), convex=prep.get("convex"),
                           cache_dir=REPO / "results/.cache/convex")
    return load_object(out)


def candidates_for(config: dict, hand, obj, hand_name: str, n: int, seed: int) -> pd.DataFrame:
    section = {**config.get("candidates", {}), **config["hands"].get(hand_name, {}).get("candidates", {})}
    section.pop("n_accepted", None)
    section["pair_mu"] = config.get("metrics", {}).get("mu", 0.5)
    params = SamplerParams.from_config(section)
    cands, _ = sample_candidates(hand, obj, n_accepted=n, seed=seed, params=params)
    return cands


def profile_shard(cands, obj, hand, variants, protocol, perturbations, seed):
    """run_shard with the world's per-phase step counters kept (World is built inside run_shard)."""
    totals = {"steps": {}, "seconds": {}}
    original = World.__exit__

    def keep(self, *exc):
        for k, v in self.phase_steps.items():
            totals["steps"][k] = totals["steps"].get(k, 0) + v
        for k, v in self.phase_seconds.items():
            totals["seconds"][k] = totals["seconds"].get(k, 0.0) + v
        return original(self, *exc)

    World.__exit__ = keep
    try:
        c0, w0 = time.process_time(), time.perf_counter()
        df = run_shard(cands, obj, hand, variants, 0, 1, protocol, perturbations, seed)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    finally:
        World.__exit__ = original
    return df, cpu, wall, totals


def job_overhead(study: Path) -> pd.DataFrame:
    """Shard jobs of a finished study: Snakemake's wall time of the job / the shard's time in stepSimulation."""
    rows = []
    for tsv in sorted((study / "benchmarks/simulate_shard").glob("*/*/*.tsv")):
        hand, obj, shard = tsv.parts[-3], tsv.parts[-2], tsv.stem
        parquet = study / hand / obj / "executions" / f"{shard}.parquet"
        if not parquet.is_file():
            continue
        wall = float(pd.read_csv(tsv, sep="\t")["s"].iloc[0])
        ex = pd.read_parquet(parquet, columns=["step_seconds", "wall_seconds"])
        rows.append({"hand": hand, "object": obj, "shard": shard, "job_s": wall,
                     "executing_s": float(ex["wall_seconds"].sum()), "step_s": float(ex["step_seconds"].sum())})
    df = pd.DataFrame(rows)
    if df.empty:
        return df
    df["ratio"] = df["job_s"] / df["step_s"]
    return df


def run(args) -> str:
    config_file, pairs = SETS[args.set]
    config = yaml.safe_load((REPO / config_file).read_text())
    default = yaml.safe_load((REPO / "config/config.yaml").read_text())
    sim = {**default["simulation"], **config.get("simulation", {})}
    protocol = dict(sim.get("protocol") or {})
    perturbations = sim.get("perturbations") or {}
    seed = int(config["seed"])
    workdir = Path(args.workdir) / args.set
    load0 = os.getloadavg()
    records, phase_rows, frames = [], [], {}
    for hand_name, obj_name in pairs:
        hand = load_hand(REPO / f"config/hands/{hand_name}/hand.yaml")
        obj = prepare(config, obj_name, workdir)
        cands = candidates_for(config, hand, obj, hand_name, args.candidates, seed)
        variants = list((config["hands"].get(hand_name, {}).get("objects", {}) or {}).get(obj_name)
                        or list(config["objects"][obj_name]["variants"]))[:2]
        for run_name in args.runs:
            overrides, shift = RUNS[run_name]
            c = cands.copy()
            c["px"] = c["px"] + shift
            df, cpu, wall, phases = profile_shard(c, obj, hand, variants, {**protocol, **overrides}, perturbations, seed)
            frames[(hand_name, obj_name, run_name)] = df
            phys = df[df["steps"] > 0]
            step_s = float(df["step_seconds"].sum())
            records.append({"hand": hand_name, "object": obj_name, "run": run_name, "candidates": len(cands),
                            "executions": len(df), "physics": len(phys), "stable": int((df["outcome"] == "stable").sum()),
                            "cpu_s": cpu, "wall_s": wall, "step_s": step_s, "steps": int(df["steps"].sum())})
            if run_name == "default":
                for ph in PHASES:
                    phase_rows.append({"hand": hand_name, "object": obj_name, "phase": ph or "pose settle",
                                       "steps": phases["steps"].get(ph, 0), "seconds": phases["seconds"].get(ph, 0.0),
                                       "physics": len(phys)})
            print(f"{hand_name} x {obj_name} [{run_name}]: {len(phys)} physics executions, {cpu:.1f} CPU s", flush=True)
    load1 = os.getloadavg()
    rec = pd.DataFrame(records)
    rec["physics_per_h_core"] = rec["physics"] / rec["cpu_s"] * 3600
    rec["us_per_step"] = rec["step_s"] / rec["steps"] * 1e6
    rec["overhead"] = rec["wall_s"] / rec["step_s"]  # both wall clock: the shard's time over its time in stepSimulation
    tot = rec.groupby("run", sort=False)[["executions", "physics", "cpu_s", "wall_s", "step_s", "steps"]].sum().reset_index()
    tot["physics_per_h_core"] = tot["physics"] / tot["cpu_s"] * 3600
    tot["us_per_step"] = tot["step_s"] / tot["steps"] * 1e6
    tot["overhead"] = tot["wall_s"] / tot["step_s"]

    def agreement(a_run: str, b_run: str) -> dict:
        rows = {"compared": f"{a_run} / {b_run}", "both_ran": 0, "only_in_one": 0, "same_outcome": 0,
                "same_failure_mode": 0, "same_final_outcome": 0}
        for hand_name, obj_name in pairs:
            a, b = frames[(hand_name, obj_name, a_run)], frames[(hand_name, obj_name, b_run)]
            m = a.merge(b, on=["grasp_id", "trial"], suffixes=("_a", "_b"), how="outer", indicator=True)
            both = m[(m["_merge"] == "both") & (m["steps_a"] > 0)]
            rows["both_ran"] += len(both)
            rows["only_in_one"] += int((m["_merge"] != "both").sum())
            rows["same_outcome"] += int((both["outcome_a"] == both["outcome_b"]).sum())
            rows["same_failure_mode"] += int((both["failure_mode_a"] == both["failure_mode_b"]).sum())
            rows["same_final_outcome"] += int((both["final_outcome_a"] == both["final_outcome_b"]).sum())
        return rows

    compared = [(a, b) for a, b in (("default", "no early exit"), ("default", "approach stepped"),
                                    ("approach stepped", "approach stepped, moved 1 um"))
                if a in args.runs and b in args.runs]
    agr = pd.DataFrame([agreement(a, b) for a, b in compared],
                       columns=["compared", "both_ran", "only_in_one", "same_outcome", "same_failure_mode",
                                "same_final_outcome"])
    agr["outcome_flips"] = agr["both_ran"] - agr["same_outcome"]
    ph = pd.DataFrame(phase_rows)
    prof = ph.groupby("phase", sort=False)[["steps", "seconds"]].sum().reset_index()
    n_phys = int(rec.loc[rec["run"] == "default", "physics"].sum())
    prof["steps_per_execution"] = prof["steps"] / n_phys
    prof["us_per_step"] = prof["seconds"] / prof["steps"].clip(lower=1) * 1e6
    prof["share_of_step_time"] = prof["seconds"] / prof["seconds"].sum()

    # cluster labels of the default run (the paper policy, clusters with min_votes), per hand
    min_votes = int(perturbations.get("min_votes", 8))
    label_rows = []
    for hand_name in dict.fromkeys(h for h, _ in pairs):
        ex = pd.concat([frames[(h, o, "default")] for h, o in pairs if h == hand_name], ignore_index=True)
        votes = cluster_votes(ex)
        lab = label_clusters(ex, min_votes=min_votes).drop_duplicates("grasp_id")
        shares = lab["category"].value_counts(normalize=True)
        label_rows.append({"hand": hand_name, "objects": ", ".join(o for h, o in pairs if h == hand_name),
                           "candidates": ex["grasp_id"].nunique(), "labelled_clusters": len(lab),
                           "short_clusters": int(((votes["votes"] < min_votes) & (votes["votes"] > 0)).sum()),
                           **{c: float(shares.get(c, 0.0)) for c in ("robust", "fragile", "futile")}})
    labels = pd.DataFrame(label_rows)
    commit, dirty = git_commit()
    pr = Protocol.from_dict(protocol)
    lines = [
        f"# Simulation benchmark: {args.set} set",
        "",
        f"`{' '.join(['.venv/bin/python', 'benchmarks/bench_simulation.py'] + sys.argv[1:])}`",
        "",
        f"Commit {commit}{' (with uncommitted changes)' if dirty else ''}; machine {machine()}; load average "
        f"{load0[0]:.2f} at the start, {load1[0]:.2f} at the end (per-core figures use this process's CPU time).",
        f"Config {config_file}: protocol {pr.time_step_hz:.0f} Hz, {pr.solver_iterations} solver iterations, lift "
        f"{pr.lift_height} m at {pr.lift_speed} m/s, hold {pr.hold_seconds} s, approach clearance "
        f"{pr.approach_clearance * 1000:g} mm; perturbations {perturbations}; {args.candidates} candidates asked per "
        "pair, one shard each.",
        "",
        "## Totals",
        "",
        markdown(tot[["run", "executions", "physics", "physics_per_h_core", "us_per_step", "overhead", "cpu_s"]]),
        "",
        "## Cluster labels",
        "",
        f"The default run's executions labelled as the study labels them (`paper` policy, clusters with at least "
        f"{min_votes} votes; `short_clusters` have fewer and are left out).",
        "",
        markdown(labels),
        "",
        "## Agreement",
        "",
        "Executions that ran physics in both runs (`only_in_one`: trials one run drew and the other did not, "
        "since a cluster's redraws follow its votes).",
        "",
        markdown(agr[["compared", "both_ran", "only_in_one", "same_outcome", "same_failure_mode", "same_final_outcome",
                      "outcome_flips"]]),
        "",
        "## Where the steps go",
        "",
        "The default run, every pair: steps per physics execution and the cost of a step in each protocol phase "
        "(`pose settle`: each stable pose settled once per shard).",
        "",
        markdown(prof[["phase", "steps_per_execution", "us_per_step", "share_of_step_time"]]),
        "",
        "## Per hand x object",
        "",
        markdown(rec[["hand", "object", "run", "candidates", "physics", "stable", "physics_per_h_core", "us_per_step",
                      "overhead"]]),
        "",
    ]
    if args.study:
        jobs = job_overhead(Path(args.study))
        if len(jobs):
            by = jobs.groupby("hand")[["job_s", "executing_s", "step_s"]].sum().reset_index()
            by = pd.concat([by, pd.DataFrame([{"hand": "all", **jobs[["job_s", "executing_s", "step_s"]].sum()}])],
                           ignore_index=True)
            by["outside_executions_s"] = by["job_s"] - by["executing_s"]
            by["ratio"] = by["job_s"] / by["step_s"]
            by["jobs"] = [int((jobs["hand"] == h).sum()) if h != "all" else len(jobs) for h in by["hand"]]
            lines += ["## Shard jobs of a finished study", "",
                      f"`{args.study}`: Snakemake's wall time of each `simulate_shard` job (benchmark files) over the "
                      "shard's time inside `stepSimulation` (its executions' `step_seconds`); `executing_s`: "
                      "the executions' own wall time, so `outside_executions_s` is start-up, loading, pose "
                      "settling and writing.", "",
                      markdown(by[["hand", "jobs", "job_s", "executing_s", "step_s", "outside_executions_s", "ratio"]]),
                      ""]
    lines += ["*Generated by `benchmarks/bench_simulation.py`.*", ""]
    text = "\n".join(lines)
    write_results(text, rec, commit,
                  Path(args.out or REPO / f"benchmarks/results/simulation{'' if args.set == 'study' else '_' + args.set}.md"))
    return text


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--set", choices=sorted(SETS), default="study")
    ap.add_argument("--candidates", type=int, default=30, help="candidates asked per hand x object")
    ap.add_argument("--workdir", default=str(REPO / "benchmarks/.work"), help="prepared objects are kept here")
    ap.add_argument("--study", default=None, help="a finished study's results/ folder: job-level overhead of its shards")
    ap.add_argument("--out", default=None, help="default benchmarks/results/simulation[_real].md")
    ap.add_argument("--runs", nargs="+", choices=list(RUNS), default=list(RUNS),
                    help="which runs (default all; 'default' alone times the protocol as configured, no agreements)")
    args = ap.parse_args()
    if "default" not in args.runs:
        ap.error("--runs must include 'default' (the phase profile and the labels come from it)")
    print(run(args))


if __name__ == "__main__":
    main()
