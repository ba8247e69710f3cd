"""benchmarks/before_after.py on two hand-made runs' tables."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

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


def test_a_run_whose_results_are_gone_is_read_back_from_an_earlier_comparison(tmp_path):
    a = _run(tmp_path / "a", [("barrett", "paper", 0.1, 800), ("sdh", "paper", 0.2, 2500)])
    b = _run(tmp_path / "b", [("sdh", "paper", 0.25, 2501), ("barrett", "paper", 0.125, 800)])
    c = _run(tmp_path / "c", [("barrett", "paper", 0.3, 790), ("sdh", "paper", float("nan"), 2400)])
    first = tmp_path / "first.md"
    ba.main([str(a), str(b), "--names", "labels", "--labels", "A", "B", "--out", str(first)])
    # B's results are gone: compare C against B's rows of the first comparison
    back = ba.tables_from_markdown(first.read_text())["labels"]
    assert list(back.columns) == ["hand", "policy", "run", "robust", "n"]
    assert back["n"].tolist() == [800, 800, 2500, 2501] and pd.api.types.is_numeric_dtype(back["robust"])
    out = tmp_path / "second.md"
    assert ba.main([str(first), str(c), "--names", "labels", "--labels", "B", "C", "--out", str(out)]) == 0
    t = ba.tables_from_markdown(out.read_text())["labels"]
    assert t["run"].tolist() == ["B", "C", "B", "C"]
    assert t["robust"].tolist()[:3] == [0.125, 0.3, 0.25] and pd.isna(t["robust"].iloc[3])
    assert t["n"].tolist() == [800, 790, 2501, 2400]
    # a label the earlier comparison does not have is an error naming the file
    with pytest.raises(SystemExit, match=r"first\.md: table 'labels' has no rows of run X"):
        ba.main([str(first), str(c), "--names", "labels", "--labels", "X", "C"])
