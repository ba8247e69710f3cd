"""Physics geometry: Hausdorff distance and pybullet step cost against part and vertex counts.

For each object (the nine bundled stand-ins at the study's scale, and a few real meshes
that ship with pybullet, pybullet_data, at the scales of their URDFs) and each named
decomposition setting, this builds the convex parts with
``graspqm.convex.convex_decomposition`` (no cache), measures their Hausdorff distance
to the mesh (``convex_hausdorff``) and times ``stepSimulation`` in a small scene: the
object resting on a plane, three box fingers pressing it at the height of its centre of
mass from 120 degrees apart (each held by a constraint of at most 5 N). Timings are the
CPU time of this single-threaded process (other jobs on a shared machine count less
than in wall time): ``step_ms`` is the best of ``--repeat`` runs of ``--steps`` steps,
after one second (240 steps) of settling.

Writes ``benchmarks/results/convex.csv`` (one row per object x setting, with the commit
and the machine), ``benchmarks/results/convex.md`` (before/after per object) and ``docs/img/convex_tradeoff.png`` (step cost against vertices and
against parts, coloured by the Hausdorff distance).

    .venv/bin/python benchmarks/bench_convex.py [--jobs 2] [--objects bowl_022 duck] [--settings before after] [--merge]
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from graspqm.convex import convex_decomposition, convex_params, convex_parts_text  # noqa: E402
from graspqm.objects import load_mesh  # noqa: E402

CONFIG = yaml.safe_load((REPO / "config" / "config.yaml").read_text())

#: Real meshes from pybullet_data: (file, scale of its URDF).
REAL = {
    "duck": ("duck.obj", 0.05),          # duck_vhacd.urdf
    "mug": ("objects/mug.obj", 1.0),     # objects/mug.urdf (open mesh)
    "bunny": ("bunny.obj", 0.1),         # no URDF: scaled to 20 cm tall
}

_ONE = {"max_tries": 1}
#: Named settings (overrides of DEFAULT_CONVEX). "before" is the study's old config;
#: "after" is the current config/config.yaml's object_prep.convex.
SETTINGS: dict[str, dict] = {
    "before": {"threshold": 0.08, "max_convex_hull": 24, "preprocess_resolution": 30, "max_part_vertices": 0, **_ONE},
    "t0.05": {"threshold": 0.05, "max_convex_hull": -1, "max_part_vertices": 0, **_ONE},
    "t0.03": {"threshold": 0.03, "max_convex_hull": -1, "max_part_vertices": 0, **_ONE},
    "t0.03 parts<=48": {"threshold": 0.03, "max_convex_hull": 48, "max_part_vertices": 0, **_ONE},
    "t0.03 v<=64": {"threshold": 0.03, "max_convex_hull": -1, "max_part_vertices": 64, **_ONE},
    "t0.03 v<=256": {"threshold": 0.03, "max_convex_hull": -1, "max_part_vertices": 256, **_ONE},
    "t0.03 v<=32": {"threshold": 0.03, "max_convex_hull": -1, "max_part_vertices": 32, **_ONE},
    "t0.03 coacd-decimate 64": {"threshold": 0.03, "max_convex_hull": -1, "decimate": True, "max_ch_vertex": 64,
                                "max_part_vertices": 0, **_ONE},
    "after": dict(CONFIG["object_prep"].get("convex") or {}),
}


def objects() -> dict[str, tuple[Path, float]]:
    """name -> (mesh file, scale): the study's nine, then the real meshes."""
    import pybullet_data

    out = {name: (REPO / e["mesh"], float(e.get("scale", 1.0))) for name, e in CONFIG["objects"].items()}
    data = Path(pybullet_data.getDataPath())
    out.update({name: (data / f, s) for name, (f, s) in REAL.items()})
    return out


def step_cost(parts_file: Path, mesh, steps: int, repeats: int) -> tuple[float, float]:
    """Best CPU ms per step of the pressing scene, and the mean object contact count."""
    import pybullet as p

    c = p.connect(p.DIRECT)
    try:
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c), physicsClientId=c)
        com = np.asarray(mesh.center_mass if mesh.is_watertight else mesh.convex_hull.center_mass)
        shape = p.createCollisionShape(p.GEOM_MESH, fileName=str(parts_file), physicsClientId=c)
        lift = -mesh.bounds[0][2] + 0.0005
        body = p.createMultiBody(0.2, shape, basePosition=(com + [0, 0, lift]).tolist(),
                                 baseInertialFramePosition=com.tolist(), physicsClientId=c)
        box = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.006, 0.006, 0.02], physicsClientId=c)
        reach = 0.5 * float(np.hypot(*mesh.extents[:2])) + 0.01
        z = float(com[2] + lift)
        for k in range(3):
            a = 2 * np.pi * k / 3
            start = [com[0] + reach * np.cos(a), com[1] + reach * np.sin(a), z]
            finger = p.createMultiBody(0.05, box, basePosition=start, physicsClientId=c)
            cid = p.createConstraint(finger, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], start, physicsClientId=c)
            p.changeConstraint(cid, [com[0], com[1], z], maxForce=5.0, physicsClientId=c)
        for _ in range(240):
            p.stepSimulation(physicsClientId=c)
        best, contacts = np.inf, []
        for _ in range(repeats):
            t0 = time.process_time()
            for _ in range(steps):
                p.stepSimulation(physicsClientId=c)
            best = min(best, time.process_time() - t0)
            contacts.append(len(p.getContactPoints(bodyA=body, physicsClientId=c)))
        return 1000.0 * best / steps, float(np.mean(contacts))
    finally:
        p.disconnect(c)


def bench_object(task: tuple[str, Path, float, list[str], int, int]) -> list[dict]:
    name, path, scale, settings, steps, repeats = task
    mesh = load_mesh(path, scale)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label in settings:
            params = convex_params(SETTINGS[label])
            t0, w0 = time.process_time(), time.perf_counter()
            try:
                dec = convex_decomposition(mesh, params)
            except Exception as e:  # a benchmark reports, it does not stop the other rows
                print(f"{name:12s} {label:24s} FAILED: {type(e).__name__}: {e}", flush=True)
                continue
            cpu, wall = time.process_time() - t0, time.perf_counter() - w0
            parts_file = Path(tmp) / f"{label}.obj"
            parts_file.write_text(convex_parts_text(dec.parts))
            ms, contacts = step_cost(parts_file, mesh, steps, repeats)
            volume = mesh.volume if mesh.is_watertight else mesh.convex_hull.volume
            rows.append({
                "object": name, "scale": scale, "setting": label, "method": dec.method,
                "threshold": dec.threshold, "coacd_runs": len(dec.tries), "n_parts": len(dec.parts),
                "n_vertices": dec.n_vertices, "max_vertices_per_part": dec.max_vertices_per_part,
                "hausdorff_mm": 1000 * dec.hausdorff["hausdorff"],
                "mesh_to_parts_mm": 1000 * dec.hausdorff["mesh_to_parts"],
                "parts_to_mesh_mm": 1000 * dec.hausdorff["parts_to_mesh"],
                "volume_ratio": dec.volume / volume, "mesh_watertight": bool(mesh.is_watertight),
                "decompose_cpu_s": cpu, "decompose_wall_s": wall, "step_ms": ms, "contacts": contacts,
            })
            r = rows[-1]
            print(f"{name:12s} {label:24s} parts {r['n_parts']:4d} vertices {r['n_vertices']:5d} "
                  f"H {r['hausdorff_mm']:6.2f} mm vol {r['volume_ratio']:.2f} step {ms:.3f} ms "
                  f"decompose {cpu:.1f} s cpu", flush=True)
    return rows


def machine() -> str:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{platform.machine()} {model} x{os.cpu_count()}, {platform.python_implementation()} {platform.python_version()}"


def commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def figure(df: pd.DataFrame, path: Path, bound: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), sharey=True, constrained_layout=True)
    norm = TwoSlopeNorm(vmin=0.0, vcenter=bound, vmax=max(3 * bound, float(df["hausdorff_mm"].clip(upper=10).max())))
    within = df["hausdorff_mm"] <= bound
    for ax, x, label in ((axes[0], "n_vertices", "vertices over all parts"), (axes[1], "n_parts", "convex parts")):
        for mask, marker in ((within, "o"), (~within, "X")):
            sc = ax.scatter(df.loc[mask, x], df.loc[mask, "step_ms"], c=df.loc[mask, "hausdorff_mm"].clip(upper=10),
                            cmap="RdYlGn_r", norm=norm, marker=marker, s=36, edgecolors="k", linewidths=0.3)
        after = df[df["setting"] == "after"]
        ax.scatter(after[x], after["step_ms"], facecolors="none", edgecolors="k", s=120, linewidths=1.0,
                   label="chosen setting (after)")
        ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("pybullet step, CPU ms")
    axes[0].legend(loc="upper left", fontsize=8)
    cb = fig.colorbar(sc, ax=axes, shrink=0.9)
    cb.set_label(f"Hausdorff distance, mm (X: above {bound:g})")
    fig.suptitle("Step cost (object on a plane, 3 pressing fingers) against vertices and parts; "
                 "every object x setting", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def summary(df: pd.DataFrame, bound: float) -> str:
    """Markdown: the before/after table per object, then every setting's totals."""
    cols = ["n_parts", "n_vertices", "max_vertices_per_part", "hausdorff_mm", "volume_ratio", "step_ms",
            "decompose_cpu_s"]
    lines = [
        "# Physics geometry: convex parts, Hausdorff distance, pybullet step cost",
        "",
        f"Commit {', '.join(sorted(df['commit'].astype(str).unique()))}; machine: {df['machine'].iloc[0]}.",
        "Step: CPU ms per `stepSimulation` of the object on a plane pressed by three box fingers (best of "
        "the repeats); decompose: CPU s of `convex_decomposition` (coacd runs and the distance measurements).",
        f"Bound: {bound:g} mm. `before` = the old config (threshold 0.08, at most 24 parts, no vertex cap, one run); "
        "`after` = config/config.yaml now.",
        "",
        "| object | parts | vertices | max/part | Hausdorff mm | parts vol / mesh vol | step ms | decompose s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, g in df.groupby("object", sort=False):
        b = g[g["setting"] == "before"]
        a = g[g["setting"] == "after"]
        if b.empty or a.empty:
            continue
        b, a = b.iloc[0], a.iloc[0]
        cells = []
        for c in cols:
            fmt = "{:.0f}" if c in ("n_parts", "n_vertices", "max_vertices_per_part") else (
                "{:.3f}" if c == "step_ms" else ("{:.1f}" if c == "decompose_cpu_s" else "{:.2f}"))
            cells.append(f"{fmt.format(b[c])} -> {fmt.format(a[c])}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "Every setting (sums and maxima over the objects):", "",
              "| setting | objects | within bound | parts | vertices | max Hausdorff mm | step ms (sum) | decompose s (sum) |",
              "|---|---|---|---|---|---|---|---|"]
    for label, g in df.groupby("setting", sort=False):
        lines.append(
            f"| {label} | {len(g)} | {int((g['hausdorff_mm'] <= bound).sum())} | {int(g['n_parts'].sum())} "
            f"| {int(g['n_vertices'].sum())} | {g['hausdorff_mm'].max():.2f} | {g['step_ms'].sum():.3f} "
            f"| {g['decompose_cpu_s'].sum():.1f} |")
    lines += ["", "Command: `.venv/bin/python benchmarks/bench_convex.py --jobs 2` (rows in `convex.csv`).", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--objects", nargs="*", help="default: the nine and the real meshes")
    ap.add_argument("--settings", nargs="*", choices=list(SETTINGS), help="default: all")
    ap.add_argument("--steps", type=int, default=240)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=1, help="objects benchmarked in parallel")
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results" / "convex.csv")
    ap.add_argument("--figure", type=Path, default=REPO / "docs" / "img" / "convex_tradeoff.png")
    ap.add_argument("--report-only", action="store_true", help="rewrite the table and figure from --out")
    ap.add_argument("--merge", action="store_true",
                    help="replace only the rows of these objects x settings in an existing --out")
    a = ap.parse_args(argv)
    bound = float(convex_params(SETTINGS["after"])["max_hausdorff_mm"])
    if a.report_only:
        df = pd.read_csv(a.out)
        figure(df, a.figure, bound)
        a.out.with_suffix(".md").write_text(summary(df, bound))
        return 0
    objs = objects()
    names = a.objects or list(objs)
    settings = a.settings or list(SETTINGS)
    tasks = [(n, objs[n][0], objs[n][1], settings, a.steps, a.repeat) for n in names]
    if a.jobs > 1:
        with Pool(a.jobs) as pool:
            rows = [r for rs in pool.map(bench_object, tasks, chunksize=1) for r in rs]
    else:
        rows = [r for t in tasks for r in bench_object(t)]
    df = pd.DataFrame(rows)
    df.insert(0, "commit", commit())
    df.insert(1, "machine", machine())
    if a.merge and a.out.is_file():
        old = pd.read_csv(a.out)
        mine = old["object"].isin(names) & old["setting"].isin(settings)
        df = pd.concat([old[~mine], df], ignore_index=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(a.out, index=False, float_format="%.4g")
    figure(df, a.figure, bound)
    a.out.with_suffix(".md").write_text(summary(df, bound))
    print(f"wrote {a.out}, {a.out.with_suffix('.md')} and {a.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
