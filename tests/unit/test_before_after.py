"""benchmarks/before_after.py on two hand-made runs' tables."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("before_after", REPO / "benchmarks/before_after.py")
ba = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ba)


def _run(root: Path, rows: list[tuple]) -> Path:
    (root / "results" / "tables").mkdir(parents=True)
    pd.DataFrame(rows, columns=["hand", "policy", "robust", "n"]).to_csv(root / "results/tables/labels.csv",
                                                                       index=False)
    return root


def test_rows_interleave_on_the_text_columns_and_a_row_of_one_run_stays(tmp_path):
    a = _run(tmp_path / "a", [("barrett", "paper", 0.1, 800), ("sdh", "paper", 0.2, 2500),
                              ("sdh", "outcome", 0.09, 2600)])
    b = _run(tmp_path / "b", [("sdh", "paper", 0.25, 2501), ("barrett", "paper", 0.12, 800),
                              ("jaw", "paper", 0.3, 10)])
    out = tmp_path / "out.md"
    assert ba.main([str(a), str(b), "--names", "labels", "--labels", "A", "B", "--where", "policy=paper",
                    "--out", str(out)]) == 0
    lines = [ln for ln in out.read_text().splitlines() if ln.startswith("| ") and "---" not in ln]
    assert lines[0].startswith("| hand | policy | run | robust | n |")
    assert [ln.split(" | ")[:3] for ln in lines[1:]] == [
        ["| barrett", "paper", "A"], ["| barrett", "paper", "B"], ["| sdh", "paper", "A"], ["| sdh", "paper", "B"],
        ["| jaw", "paper", "B"]]
    assert "| sdh | paper | B | 0.25 | 2501 |" in out.read_text()
    assert "outcome" not in out.read_text().split("## labels")[1]  # filtered out
