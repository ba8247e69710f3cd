"""Two studies' summary tables side by side: each row of run A followed by the same row of run B.

For a change that alters the data (candidates, executions, labels), the README says what moved.
This stacks ``results/tables/NAME.csv`` of two finished runs, row by row on the table's leading
text columns (or ``--key``), with a ``run`` column naming each run, into one Markdown table per NAME.

    .venv/bin/python benchmarks/before_after.py RUN_A RUN_B --names plan_vs_execution label_sensitivity \\
        [--labels ed058d5 cb097be] [--key hand] [--where policy=paper] [--out FILE.md]

``RUN_A``/``RUN_B`` are directories holding ``results/``. ``--where COL=VALUE`` keeps the
rows where a column has that value (in tables that have the column).

A run whose ``results/`` is gone can still be compared from a comparison written earlier:
give that Markdown file (``benchmarks/results/before_after_C.md``) as ``RUN_A`` or ``RUN_B``
and the run's label in ``--labels``; its rows with that ``run`` are read back (as rounded
there, to 3 decimals).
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


def tables_from_markdown(text: str) -> dict[str, pd.DataFrame]:
    """The tables of a :func:`main` output, by name (the ``## heading`` with ``_`` for spaces);
    cells that read as numbers become numbers ("nan" too)."""
    out, name, lines = {}, None, []

    def flush():
        if name and len(lines) >= 2:
            head = [c.strip() for c in lines[0].strip().strip("|").split("|")]
            rows = [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in lines[2:]]
            df = pd.DataFrame(rows, columns=head)
            for c in df.columns:
                num = pd.to_numeric(df[c], errors="coerce")
                if num.notna().sum() == (df[c].str.lower() != "nan").sum():
                    df[c] = num
            out[name] = df

    for ln in text.splitlines():
        if ln.startswith("## "):
            flush()
            name, lines = ln[3:].strip().replace(" ", "_"), []
        elif ln.startswith("|") and name:
            lines.append(ln)
    flush()
    return out


def _table(run: Path, name: str, label: str) -> pd.DataFrame:
    """``results/tables/NAME.csv`` of a run directory, or the rows of run ``label`` in an earlier output."""
    if run.suffix == ".md":
        tables = tables_from_markdown(run.read_text())
        if name not in tables:
            raise SystemExit(f"{run}: no table '{name.replace('_', ' ')}'")
        df = tables[name]
        if label not in set(df["run"]):
            raise SystemExit(f"{run}: table '{name.replace('_', ' ')}' has no rows of run {label}")
        return df[df["run"] == label].drop(columns=["run"]).reset_index(drop=True)
    path = run / "results" / "tables" / f"{name}.csv"
    if not path.is_file():
        raise SystemExit(f"{path}: not found")
    return pd.read_csv(path)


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
        for run, label in zip((args.run_a, args.run_b), labels):
            df = _table(run, name, label)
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
