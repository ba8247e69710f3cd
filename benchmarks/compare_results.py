"""Are two runs' outputs the same? Every table, JSON and text file under A/results and B/results.

For checking that a behaviour-preserving change (a reorganisation, a speed-up that must
not move a number) left every stage's output as it was: run the same config before and
after the change into two folders, then

    .venv/bin/python benchmarks/compare_results.py RUN_A RUN_B

- Parquet and CSV tables, every one under results/ (not only the ones
  ``tests/cluster/compare_runs.py`` checks for the cluster and interrupt tests): read and
  compared as it does, ``assert_frame_equal(check_exact=True)`` without its ``VARYING``
  columns (wall-clock seconds, MLflow's ids);
- JSON: equal once timing keys and the run's and the repository's absolute paths are set aside;
- Markdown, HTML and LaTeX: byte for byte.

MLflow's store, its artifacts and the convex cache are skipped. Exit status 1 when
anything differs or is only in one run.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.cluster.compare_runs import VARYING, read  # noqa: E402  (one definition of a run's varying columns)

SKIP_DIRS = ("mlartifacts", ".cache", "mlruns")


def files(root: Path, suffixes: tuple[str, ...]) -> list[Path]:
    return sorted(p.relative_to(root) for p in root.rglob("*")
                  if p.suffix in suffixes and not any(s in p.parts for s in SKIP_DIRS))


def normalised(obj, roots: tuple[str, ...]):
    """JSON without timing keys, with the run folders' paths replaced by ``<root>``."""
    if isinstance(obj, dict):
        return {k: normalised(v, roots) for k, v in obj.items() if not re.search(r"seconds|time", k)}
    if isinstance(obj, list):
        return [normalised(v, roots) for v in obj]
    if isinstance(obj, str):
        # the repository each run came from (sidecar, URDF and mesh paths): its folders are the same
        obj = re.sub(r"^/\S*?/(?=(config|resources|results)/)", "<repo>/", obj)
        for r in roots:
            obj = re.sub(re.escape(r) + r"(?=/|$)", "<root>", obj)
    return obj


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_a", type=Path)
    ap.add_argument("run_b", type=Path)
    args = ap.parse_args(argv)
    a, b = args.run_a / "results", args.run_b / "results"
    bad = 0
    ta, tb = files(a, (".parquet", ".csv")), files(b, (".parquet", ".csv"))
    for rel in sorted(set(ta) ^ set(tb)):
        print("only in", "A" if rel in ta else "B", rel)
        bad += 1
    same, ignored = 0, set()
    for rel in sorted(set(ta) & set(tb)):
        da, db = read(a / rel), read(b / rel)
        drop = {c for c in (*da.columns, *db.columns) if c in VARYING}
        ignored |= drop
        try:
            pd.testing.assert_frame_equal(da.drop(columns=list(drop), errors="ignore"),
                                          db.drop(columns=list(drop), errors="ignore"), check_exact=True)
            ok = True
        except AssertionError as e:
            ok = False
            print("DIFF", rel, " ".join(str(e).splitlines()[:4]))
        same += ok
        bad += not ok
    print(f"tables: {len(set(ta) & set(tb))} compared, {same} identical; columns left out: {sorted(ignored)}")
    roots = tuple(str(p.resolve()) for p in (args.run_a, args.run_b))
    js = files(a, (".json",))
    jd = [r for r in js if not (b / r).exists()
          or normalised(json.loads((a / r).read_text()), roots) != normalised(json.loads((b / r).read_text()), roots)]
    print(f"json: {len(js)} compared, {len(js) - len(jd)} the same", *map(str, jd))
    ts = files(a, (".md", ".html", ".tex"))
    td = [r for r in ts if not (b / r).exists() or (a / r).read_bytes() != (b / r).read_bytes()]
    print(f"md/html/tex: {len(ts)} compared, {len(ts) - len(td)} byte-identical", *map(str, td))
    bad += len(jd) + len(td)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
