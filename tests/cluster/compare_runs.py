"""Compare two working directories of the same study: every table identical apart from timing.

    python tests/cluster/compare_runs.py WORKDIR_A WORKDIR_B

Compared: the gathered executions, candidates and metrics of every hand x object, the
datasets, the model results and every CSV under results/tables/. Timing columns
(wall-clock seconds) and MLflow's run ids differ from run to run and are left out; every
other column must be equal, value for value (floats exactly). Exits 1 with the first
differences when the runs differ, 0 when they agree; prints what it compared.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

# Columns that measure the run, not the study (wall-clock time, MLflow's random run ids).
VARYING = {"wall_seconds", "step_seconds", "fit_seconds", "run_id", "model_uri"}
PATTERNS = (
    "results/*/*/executions.parquet",
    "results/*/*/candidates.parquet",
    "results/*/*/metrics_norm.parquet",
    "results/datasets/*.parquet",
    "results/models/*/*/*/results.parquet",
    "results/tables/*.csv",
)


def read(path: Path) -> pd.DataFrame:
    if path.suffix == ".parquet":
        return pd.read_parquet(path)
    if not path.read_text().strip():  # a table with nothing in it (e.g. no confusion matrix to show)
        return pd.DataFrame()
    return pd.read_csv(path)


def differences(a: Path, b: Path) -> tuple[list[str], list[str]]:
    """(files compared, differences found) between working directories ``a`` and ``b``."""
    compared, problems = [], []
    for pattern in PATTERNS:
        names = sorted({p.relative_to(a) for p in a.glob(pattern)} | {p.relative_to(b) for p in b.glob(pattern)})
        if not names:
            problems.append(f"{pattern}: no file in either run")
        for name in names:
            if not (a / name).exists() or not (b / name).exists():
                problems.append(f"{name}: only in {a if (a / name).exists() else b}")
                continue
            x, y = read(a / name), read(b / name)
            x = x.drop(columns=[c for c in x.columns if c in VARYING])
            y = y.drop(columns=[c for c in y.columns if c in VARYING])
            try:
                pd.testing.assert_frame_equal(x, y, check_exact=True)
            except AssertionError as e:
                problems.append(f"{name}: {str(e)[:600]}")
            compared.append(f"{name} ({len(x)} rows)")
    return compared, problems


def main(argv: list[str]) -> int:
    a, b = Path(argv[0]), Path(argv[1])
    compared, problems = differences(a, b)
    print(f"compared {len(compared)} tables of {a} and {b} (ignoring {', '.join(sorted(VARYING))}):")
    for c in compared:
        print(f"  {c}")
    if problems:
        print(f"{len(problems)} difference(s):")
        for p in problems:
            print(f"  {p}")
        return 1
    print("identical")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
