"""Candidate planning speed: accepted candidates per second per core, with the rejection breakdown.

    .venv/bin/python benchmarks/bench_candidates.py                # Barrett x bottle_050, SDH x bowl_022
    .venv/bin/python benchmarks/bench_candidates.py --n 100 300 400 --repeat 5 --seeds 1 2 3 4 5  # the README's
    .venv/bin/python benchmarks/bench_candidates.py --n 300 --pair parallel_jaw:lemon_003
    .venv/bin/python benchmarks/bench_candidates.py --pair barrett:bottle_050@/path/to/hand.yaml

One process, one core (one BLAS thread): the figure is accepted candidates over the
process's CPU seconds (rejected attempts and the planner's set-up included), so it
does not depend on what else the machine runs. Timings vary by about 10 % from run to
run on a shared machine: ``--repeat`` reports the median and the range. Writes
``benchmarks/results/candidates.md``.
"""

from __future__ import annotations

import os

# A per-core figure: BLAS / OpenMP must not use the other core.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _object(name: str):
    from graspqm.objects import ObjectModel, load_mesh, load_object, prepare_object

    prepared = ROOT / "results" / "objects" / name
    if (prepared / "properties.json").is_file():
        return load_object(prepared)
    mesh = load_mesh(ROOT / "resources" / "objects" / f"{name}.obj")
    mesh, props = prepare_object(ROOT / "resources" / "objects" / f"{name}.obj", name=name, mesh=mesh,
                                 max_stable_poses=4)
    return ObjectModel(mesh=mesh, properties=props, convex_path=Path("unused"))


def bench(hand_name: str, obj_name: str, n: int, seed: int, sidecar: Path | None, max_attempts: int | None):
    from graspqm.planning.candidates import sample_candidates
    from graspqm.hands import load_hand

    hand = load_hand(sidecar or ROOT / "config" / "hands" / hand_name / "hand.yaml")
    obj = _object(obj_name)
    w0, c0 = time.perf_counter(), time.process_time()
    df, summary = sample_candidates(hand, obj, n, seed, max_attempts=max_attempts)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    counts = dict(zip(summary.reason[summary.family == "all"], summary["count"][summary.family == "all"]))
    return {
        "hand": hand_name, "object": obj_name, "sidecar": str(sidecar or "default"),
        "accepted": len(df), "attempts": counts["attempts"], "cpu_s": cpu, "wall_s": wall,
        "accepted_per_cpu_s": len(df) / cpu, "attempts_per_cpu_s": counts["attempts"] / cpu,
        "rejections": {k: v for k, v in counts.items() if k not in ("attempts", "accepted")},
        "contacts": df.n_contacts.value_counts().sort_index().to_dict(),
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pair", action="append", help="hand:object or hand:object@sidecar (repeatable)")
    ap.add_argument("--n", type=int, nargs="+", default=[200],
                    help="accepted candidates per pair; several values give a row each")
    ap.add_argument("--repeat", type=int, default=1,
                    help="runs per row; the table gives the median and the range (timings vary run to run)")
    ap.add_argument("--max-attempts", type=int, default=None)
    ap.add_argument("--seed", type=int, default=20190401)
    ap.add_argument("--seeds", type=int, nargs="*", default=[],
                    help="also one run per seed and size: how much the figure owes to one seed's luck "
                         "(the acceptance of a few hundred attempts varies)")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "candidates.md")
    argv = sys.argv[1:] if argv is None else argv
    args = ap.parse_args(argv)
    pairs = []  # (hand, object, sidecar or None) from "hand:object[@sidecar]"
    for spec in args.pair or ["barrett:bottle_050", "sdh:bowl_022"]:
        pair, _, sidecar = spec.partition("@")
        pairs.append((*pair.split(":"), Path(sidecar) if sidecar else None))
    rows = []
    for h, o, sidecar in pairs:
        for n in args.n:
            runs = [bench(h, o, n, args.seed, sidecar, args.max_attempts) for _ in range(max(args.repeat, 1))]
            rate = sorted(r["accepted_per_cpu_s"] for r in runs)
            r = dict(runs[0], n=n, rate=float(np.median(rate)), rate_lo=rate[0], rate_hi=rate[-1],
                     attempts_rate=float(np.median([x["attempts_per_cpu_s"] for x in runs])),
                     cpu=float(np.median([x["cpu_s"] for x in runs])))
            rows.append(r)
            print(f"{h} x {o}, n={n}: {r['accepted']} accepted of {r['attempts']} attempts, "
                  f"{r['rate']:.1f} accepted/s/core (range {r['rate_lo']:.1f}-{r['rate_hi']:.1f} over {len(runs)} "
                  f"runs; {r['attempts_rate']:.1f} attempts/s), cpu {r['cpu']:.2f} s; rejections {r['rejections']}")
    lines = [
        "# Candidate planning speed",
        "",
        f"`{' '.join(['benchmarks/bench_candidates.py'] + argv)}` on {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, one process, one BLAS thread. Accepted per second per core = "
        "accepted candidates / process CPU seconds, rejected attempts and the planner's set-up included; median "
        "and range over the repeated runs. Target: 100.",
        "",
        "| hand | object | sidecar | accepted | attempts | accepted/s/core (median, range) | attempts/s/core "
        "| cpu s | contacts (n: count) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['hand']} | {r['object']} | {r['sidecar']} | {r['accepted']} | {r['attempts']} | "
                     f"{r['rate']:.1f} ({r['rate_lo']:.1f}-{r['rate_hi']:.1f}) | {r['attempts_rate']:.1f} | "
                     f"{r['cpu']:.2f} | {r['contacts']} |")
    lines += ["", "Rejections by reason:", "", "| hand | object | accepted | " + " | ".join(rows[0]["rejections"])
              + " |", "|---|---|---|" + "---|" * len(rows[0]["rejections"])]
    for r in rows:
        lines.append(f"| {r['hand']} | {r['object']} | {r['accepted']} | "
                     + " | ".join(str(v) for v in r["rejections"].values()) + " |")
    spread = []
    for h, o, sidecar in pairs if args.seeds else []:
        for n in args.n:
            rates = [bench(h, o, n, sd, sidecar, args.max_attempts) for sd in args.seeds]
            acc = [r["accepted_per_cpu_s"] for r in rates]
            spread.append((h, o, n, acc, [r["attempts"] for r in rates]))
            print(f"{h} x {o}, n={n}, seeds {args.seeds}: " + ", ".join(f"{a:.1f}" for a in acc))
    if spread:
        lines += ["", f"Across seeds {', '.join(map(str, args.seeds))} (one run each): accepted/s/core, and the "
                  "attempts each needed", "", "| hand | object | accepted | per seed | mean | attempts |",
                  "|---|---|---|---|---|---|"]
        for h, o, n, acc, att in spread:
            lines.append(f"| {h} | {o} | {n} | {', '.join(f'{a:.1f}' for a in acc)} | {np.mean(acc):.1f} | "
                         f"{', '.join(map(str, att))} |")
    lines += ["", "acceptance = accepted / attempts; accepted/s/core = attempts/s/core x acceptance. The attempt "
              "rate is the planner's speed; the acceptance is set by the hand and the object (how often the "
              "object fits into the open hand), see docs/candidates.md."]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
