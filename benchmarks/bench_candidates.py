"""Candidate planning speed: accepted candidates per second per core, with the rejection breakdown.

    .venv/bin/python benchmarks/bench_candidates.py                # Barrett x bottle_050, SDH x bowl_022
    .venv/bin/python benchmarks/bench_candidates.py --n 300 --pair parallel_jaw:lemon_003
    .venv/bin/python benchmarks/bench_candidates.py --pair barrett:bottle_050@/path/to/hand.yaml

One process, one core: the figure is accepted candidates over the process's CPU
seconds (rejected attempts included in the time), so it does not depend on what else
the machine runs; wall seconds are printed beside it. Writes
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
    from graspqm.candidates import sample_candidates
    from graspqm.hands import load_hand

    hand = load_hand(sidecar or ROOT / "config" / "hands" / hand_name / "hand.yaml")
    obj = _object(obj_name)
    w0, c0 = time.perf_counter(), time.process_time()
    df, summary = sample_candidates(hand, obj, n, seed, max_attempts=max_attempts)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    counts = dict(zip(summary.reason, summary["count"]))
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
    ap.add_argument("--n", type=int, default=200, help="accepted candidates per pair")
    ap.add_argument("--max-attempts", type=int, default=None)
    ap.add_argument("--seed", type=int, default=20190401)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "candidates.md")
    argv = sys.argv[1:] if argv is None else argv
    args = ap.parse_args(argv)
    rows = []
    for spec in args.pair or ["barrett:bottle_050", "sdh:bowl_022"]:
        pair, _, sidecar = spec.partition("@")
        h, o = pair.split(":")
        r = bench(h, o, args.n, args.seed, Path(sidecar) if sidecar else None, args.max_attempts)
        rows.append(r)
        print(f"{h} x {o}: {r['accepted']} accepted of {r['attempts']} attempts, "
              f"{r['accepted_per_cpu_s']:.1f} accepted/s/core ({r['attempts_per_cpu_s']:.1f} attempts/s), "
              f"cpu {r['cpu_s']:.1f} s, wall {r['wall_s']:.1f} s; rejections {r['rejections']}")
    lines = [
        "# Candidate planning speed",
        "",
        f"`{' '.join(['benchmarks/bench_candidates.py'] + argv)}` on {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, one process. Accepted per second per core = accepted candidates / "
        "process CPU seconds, rejected attempts included. Target: 100.",
        "",
        "| hand | object | sidecar | accepted | attempts | accepted/s/core | attempts/s/core | cpu s | wall s |"
        " contacts (n: count) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['hand']} | {r['object']} | {r['sidecar']} | {r['accepted']} | {r['attempts']} | "
                     f"{r['accepted_per_cpu_s']:.1f} | {r['attempts_per_cpu_s']:.1f} | {r['cpu_s']:.1f} | "
                     f"{r['wall_s']:.1f} | {r['contacts']} |")
    lines += ["", "Rejections by reason:", "", "| hand | object | " + " | ".join(rows[0]["rejections"]) + " |",
              "|---|---|" + "---|" * len(rows[0]["rejections"])]
    for r in rows:
        lines.append(f"| {r['hand']} | {r['object']} | " + " | ".join(str(v) for v in r["rejections"].values()) + " |")
    lines += ["", "acceptance = accepted / attempts; accepted/s/core = attempts/s/core x acceptance. The attempt "
              "rate is the planner's speed; the acceptance is set by the hand and the object (how often the "
              "object fits into the open hand), see docs/candidates.md."]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
