"""Two studies' summary tables side by side: each row of run A followed by the same row of run B.

For a change that alters the data (candidates, executions, labels), the README says what moved.
This stacks ``results/tables/NAME.csv`` of two finished runs, row by row on the table's leading
text columns (or ``--key``), with a ``run`` column naming each run, into one Markdown table per NAME.

    .venv/bin/python benchmarks/before_after.py RUN_A RUN_B --names plan_vs_execution label_sensitivity \\
        [--labels ed058d5 cb097be] [--key hand] [--where policy=paper] [--out FILE.md]

``RUN_A``/``RUN_B`` are directories holding ``results/``. ``--where COL=VALUE`` keeps the
rows where a column has that value (in tables that have the column).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from graspqm.tables import markdown_table  # noqa: E402


def before_after(a: pd.DataFrame, b: pd.DataFrame, labels: tuple[str, str], key: list[str] | None = None) -> pd.DataFrame:
    """Rows of ``a`` and ``b`` interleaved on ``key`` (default: the leading text columns), A first,
    with a ``run`` column; a key in one run only keeps its one row."""
    if not key:
        key = []
        for c in a.columns:
            if pd.api.types.is_numeric_dtype(a[c]) or pd.api.types.is_bool_dtype(a[c]):
                break
            key.append(c)
        key = key or [a.columns[0]]
    missing = [k for k in key if k not in a.columns or k not in b.columns]
    if missing:
        raise SystemExit(f"key columns {missing} are not in both tables")
    both = pd.concat([a.assign(run=labels[0], _order=0), b.assign(run=labels[1], _order=1)], ignore_index=True)
    first = {k: i for i, k in enumerate(dict.fromkeys(map(tuple, both[key].to_numpy())))}
    both["_key"] = [first[tuple(r)] for r in both[key].to_numpy()]
    both = both.sort_values(["_key", "_order"], kind="stable").drop(columns=["_key", "_order"])
    return both[key + ["run"] + [c for c in both.columns if c not in key and c != "run"]].reset_index(drop=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_a", type=Path)
    ap.add_argument("run_b", type=Path)
    ap.add_argument("--names", nargs="+", required=True, help="tables under results/tables/ (without .csv)")
    ap.add_argument("--labels", nargs=2, default=None, help="run names in the run column (default: the paths)")
    ap.add_argument("--key", nargs="+", default=None, help="columns that identify a row (default: the leading text columns)")
    ap.add_argument("--where", action="append", default=[], help="COL=VALUE: keep those rows")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    labels = tuple(args.labels or (str(args.run_a), str(args.run_b)))
    parts = [f"# {labels[0]} against {labels[1]}\n\n`python benchmarks/before_after.py {args.run_a} {args.run_b} "
             f"--names {' '.join(args.names)}" + "".join(f" --where {w}" for w in args.where) + "`\n"]
    for name in args.names:
        tables = []
        for run in (args.run_a, args.run_b):
            path = run / "results" / "tables" / f"{name}.csv"
            if not path.is_file():
                raise SystemExit(f"{path}: not found")
            df = pd.read_csv(path)
            for w in args.where:
                col, _, value = w.partition("=")
                if col in df.columns:
                    df = df[df[col].astype(str) == value]
            tables.append(df)
        parts.append(f"## {name.replace('_', ' ')}\n\n" + markdown_table(before_after(*tables, labels, args.key).round(3)) + "\n")
    text = "\n".join(parts)
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
