"""Time the objects stage (``run_prepare_object``) on the nine bundled stand-ins.

Each object is prepared twice into a temporary folder: first with an empty convex
decomposition cache (cold: coacd runs), then again with the cache filled (warm).
Prints a table (object, faces, parts, seconds cold, seconds warm) with totals and
writes it to ``benchmarks/results/objects.md``.

    .venv/bin/python benchmarks/bench_objects.py [--threshold 0.08] [--max-parts 24]
"""

from __future__ import annotations

import argparse
import logging
import platform
import tempfile
import time
from pathlib import Path

from graspqm.io import write_text
from graspqm.convex import DEFAULT_CONVEX
from graspqm.stages.objects import run_prepare_object
from graspqm.standins import NAMES

REPO = Path(__file__).resolve().parents[1]


def bench(convex: dict, out_root: Path) -> list[dict]:
    """Cold then warm ``run_prepare_object`` per stand-in; one row per object."""
    log = logging.getLogger("bench_objects")
    cache = out_root / "cache"
    rows = []
    for name in NAMES:
        mesh = REPO / "resources" / "objects" / f"{name}.obj"
        times, cpu = [], []
        for run in ("cold", "warm"):
            t0, c0 = time.perf_counter(), time.process_time()
            props = run_prepare_object(
                mesh, out_root / run / name, name=name, variants={"standard": {"density": 500.0}},
                convex=convex, cache_dir=cache, log=log,
            )
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        rows.append(
            {
                "object": name,
                "faces": props.n_faces,
                "parts": props.convex["n_parts"],
                "method": props.convex["method"],
                "parts_volume": props.convex["volume"] / props.volume,
                "vertices": props.convex["n_vertices"],
                "hausdorff": props.convex["hausdorff_mm"],
                "cold_cpu": cpu[0],
                "poses": len(props.stable_poses),
                "cold": times[0],
                "warm": times[1],
            }
        )
        print(f"{name:12s} {times[0]:6.2f} s cold {times[1]:6.2f} s warm", flush=True)
    return rows


def table(rows: list[dict], convex: dict) -> str:
    lines = [
        "# Objects stage: run_prepare_object on the nine stand-ins",
        "",
        f"Machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}; "
        "one process. Cold = empty convex cache (coacd runs), warm = rerun with the cache filled.",
        f"coacd parameters: `{ {k: v for k, v in convex.items()} }`.",
        "`parts vol` is the volume of the convex parts over the mesh volume (1.00 = exact); "
        "`vertices` over all parts; `H mm` their Hausdorff distance to the mesh. Seconds are wall "
        "clock; `cold cpu s` is this process's CPU time (coacd runs on one thread).",
        "",
        "| object | faces | parts | vertices | H mm | method | parts vol | poses | cold s | cold cpu s | warm s |",
        "|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['object']} | {r['faces']} | {r['parts']} | {r['vertices']} | {r['hausdorff']:.2f} | {r['method']} "
            f"| {r['parts_volume']:.2f} | {r['poses']} | {r['cold']:.2f} | {r['cold_cpu']:.2f} | {r['warm']:.2f} |"
        )
    lines.append(
        f"| **total** | {sum(r['faces'] for r in rows)} | {sum(r['parts'] for r in rows)} "
        f"| {sum(r['vertices'] for r in rows)} | | | | {sum(r['poses'] for r in rows)} "
        f"| {sum(r['cold'] for r in rows):.2f} | {sum(r['cold_cpu'] for r in rows):.2f} | {sum(r['warm'] for r in rows):.2f} |"
    )
    lines += ["", "Command: `.venv/bin/python benchmarks/bench_objects.py`", ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threshold", type=float, default=DEFAULT_CONVEX["threshold"])
    parser.add_argument("--max-parts", type=int, default=DEFAULT_CONVEX["max_convex_hull"])
    parser.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "objects.md"))
    args = parser.parse_args()
    convex = {**DEFAULT_CONVEX, "threshold": args.threshold, "max_convex_hull": args.max_parts}
    with tempfile.TemporaryDirectory(prefix="bench_objects_") as tmp:
        rows = bench(convex, Path(tmp))
    text = table(rows, convex)
    print()
    print(text)
    write_text(text, args.out)


if __name__ == "__main__":
    main()
