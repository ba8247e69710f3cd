"""Is the physics converged? Outcomes and step cost against pybullet's solver iterations.

pybullet's constraint solver is iterative (projected Gauss-Seidel over contacts, joint
motors and the palm constraint), stopped after ``solver_iterations`` sweeps. Too few and
contact friction is under-resolved: a grip that would hold slips. A setting is converged
when more iterations no longer change outcomes beyond chaos (what moving every grasp by
1 um changes, the baseline of ``bench_simulation.py``), and biased when the changes go
one way.

For each hand x object of ``bench_simulation.py``'s set, the same candidates (planned as
the study plans them) run one shard at each iteration count, everything else as
configured. Reported per pair and count: physics executions, stable ones, us per
``stepSimulation``, physics executions per hour per core; and, against the largest count
(the reference), over the executions that ran physics in both: outcomes that differ,
split into ``to_stable`` (unstable here, stable at the reference) and ``to_unstable``.
The last run is the configured count with every grasp moved 1 um (``moved 1 um``): its
differences from the configured run are the chaos a converged setting should show.

Usage::

    .venv/bin/python benchmarks/bench_solver.py [--iterations 50 100 200] [--multibody 100 200 --reference '200 multibody'] [--candidates 15] [--out benchmarks/results/solver_iterations.md]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import pandas as pd
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO / "src"))

from bench_simulation import (SETS, candidates_for, git_commit, machine, markdown, prepare,  # noqa: E402
                              profile_shard, write_results)
from graspqm.hands import load_hand  # noqa: E402
from graspqm.labels import label_clusters  # noqa: E402
from graspqm.simulation import Protocol  # noqa: E402


def compare(a: pd.DataFrame, ref: pd.DataFrame) -> dict:
    """Outcome differences of ``a`` against ``ref`` over the trials that ran physics in both."""
    m = a.merge(ref, on=["grasp_id", "trial"], suffixes=("", "_ref"))
    m = m[(m["steps"] > 0) & (m["steps_ref"] > 0)]
    voting = m["outcome"].isin(["stable", "unstable"]) & m["outcome_ref"].isin(["stable", "unstable"])
    return {"both_ran": len(m), "differ": int((m["outcome"] != m["outcome_ref"]).sum()),
            "to_stable": int((voting & (m["outcome"] == "unstable") & (m["outcome_ref"] == "stable")).sum()),
            "to_unstable": int((voting & (m["outcome"] == "stable") & (m["outcome_ref"] == "unstable")).sum())}


def run(args) -> str:
    config_file, pairs = SETS[args.set]
    config = yaml.safe_load((REPO / config_file).read_text())
    default = yaml.safe_load((REPO / "config/config.yaml").read_text())
    sim = {**default["simulation"], **config.get("simulation", {})}
    protocol = dict(sim.get("protocol") or {})
    perturbations = sim.get("perturbations") or {}
    min_votes = int(perturbations.get("min_votes", 8))
    seed = int(config["seed"])
    configured = Protocol.from_dict(protocol).solver_iterations
    counts = sorted(set(args.iterations))
    # (name, iterations, shift, protocol overrides): the object as configured, then as a one-link
    # multibody (the physics before rigid_object), then the chaos run
    runs = [(str(n), n, 0.0, {}) for n in counts]
    runs += [(f"{n} multibody", n, 0.0, {"rigid_object": False}) for n in sorted(set(args.multibody))]
    runs += [(f"{configured}, moved 1 um", configured, 1e-6, {})]
    ref_name = args.reference or str(counts[-1])
    if ref_name not in [r[0] for r in runs]:
        raise SystemExit(f"--reference {ref_name!r} is not one of the runs {[r[0] for r in runs]}")
    records, label_rows = [], []
    for hand_name, obj_name in pairs:
        hand = load_hand(REPO / f"config/hands/{hand_name}/hand.yaml")
        obj = prepare(config, obj_name, Path(args.workdir) / args.set)
        cands = candidates_for(config, hand, obj, hand_name, args.candidates, seed)
        variants = list((config["hands"].get(hand_name, {}).get("objects", {}) or {}).get(obj_name)
                        or list(config["objects"][obj_name]["variants"]))[:2]
        frames = {}
        for name, n, shift, overrides in runs:
            c = cands.copy()
            c["px"] = c["px"] + shift
            df, cpu, _, _ = profile_shard(c, obj, hand, variants, {**protocol, **overrides, "solver_iterations": n},
                                          perturbations, seed)
            frames[name] = df
            phys = df[df["steps"] > 0]
            records.append({"hand": hand_name, "object": obj_name, "run": name, "physics": len(phys),
                            "stable": int((df["outcome"] == "stable").sum()),
                            "us_per_step": float(df["step_seconds"].sum()) / max(int(df["steps"].sum()), 1) * 1e6,
                            "physics_per_h_core": len(phys) / cpu * 3600, "cpu_s": cpu})
            print(f"{hand_name} x {obj_name} [{name} iterations]: {len(phys)} physics, "
                  f"{records[-1]['stable']} stable, {cpu:.1f} CPU s", flush=True)
        for rec_row, (name, _, shift, _) in zip(records[-len(runs):], runs):
            against = str(configured) if shift else ref_name
            rec_row.update({"against": against, **compare(frames[name], frames[against])})
            lab = label_clusters(frames[name], min_votes=min_votes).drop_duplicates("grasp_id")
            label_rows.append({"hand": hand_name, "object": obj_name, "run": name, "clusters": len(lab),
                               **{c: int((lab["category"] == c).sum()) for c in ("robust", "fragile", "futile")}})
    rec = pd.DataFrame(records)
    labels = pd.DataFrame(label_rows)
    by_hand = labels.groupby(["hand", "run"], sort=False)[["clusters", "robust", "fragile", "futile"]].sum().reset_index()
    tot = rec.groupby("run", sort=False)[["physics", "stable", "cpu_s", "both_ran", "differ", "to_stable",
                                          "to_unstable"]].sum().reset_index()
    tot["physics_per_h_core"] = tot["physics"] / tot["cpu_s"] * 3600
    commit, dirty = git_commit()
    lines = [
        "# Solver iterations: is the physics converged?",
        "",
        f"`{' '.join(['.venv/bin/python', 'benchmarks/bench_solver.py'] + sys.argv[1:])}`",
        "",
        f"Commit {commit}{' (with uncommitted changes)' if dirty else ''}; machine {machine()}; load average "
        f"{os.getloadavg()[0]:.2f} at the end. Set `{args.set}` ({config_file}), {args.candidates} candidates asked "
        f"per pair, one shard each, protocol as configured ({configured} iterations) but for `solver_iterations`. "
        f"`differ`, `to_stable`, `to_unstable`: against the `{ref_name}` run (the `moved 1 um` run: against the "
        f"configured {configured}), over the executions that ran physics in both. `multibody`: the object as a "
        "one-link multibody instead of a rigid body (`rigid_object: false`, the physics before it).",
        "",
        "## Totals",
        "",
        markdown(tot[["run", "physics", "stable", "both_ran", "differ", "to_stable", "to_unstable",
                      "physics_per_h_core"]]),
        "",
        "## Cluster labels per hand",
        "",
        f"`paper` policy, clusters with at least {min_votes} votes.",
        "",
        markdown(by_hand),
        "",
        "## Per hand x object",
        "",
        markdown(rec[["hand", "object", "run", "physics", "stable", "against", "both_ran", "differ", "to_stable",
                      "to_unstable", "us_per_step", "physics_per_h_core"]]),
        "",
        "*Generated by `benchmarks/bench_solver.py`.*",
        "",
    ]
    text = "\n".join(lines)
    write_results(text, rec, commit, Path(args.out))
    return text


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--set", choices=sorted(SETS), default="study")
    ap.add_argument("--iterations", type=int, nargs="+", default=[50, 100, 200])
    ap.add_argument("--multibody", type=int, nargs="*", default=[], help="iteration counts also run with the object "
                    "as a one-link multibody (rigid_object: false)")
    ap.add_argument("--reference", default=None, help="the run the others are compared with (default: the largest "
                    "--iterations count), e.g. '200 multibody'")
    ap.add_argument("--candidates", type=int, default=15, help="candidates asked per hand x object")
    ap.add_argument("--workdir", default=str(REPO / "benchmarks/.work"), help="prepared objects are kept here")
    ap.add_argument("--out", default=str(REPO / "benchmarks/results/solver_iterations.md"))
    print(run(ap.parse_args()))


if __name__ == "__main__":
    main()
