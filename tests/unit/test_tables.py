"""Tables I and II beside the paper's, and the beyond-the-paper summary, from a hand-made results frame."""

from __future__ import annotations

import itertools

import pandas as pd
import pytest

from graspqm.labels import SEVEN
from graspqm.tables import (
    PAPER_TABLE1,
    PAPER_TABLE2,
    beyond_summary,
    display_table,
    table1,
    table2,
    to_latex,
    to_markdown,
    write_all_tables,
)


def _row(table, dataset, scheme, fset, clf, split, cv, test, base=0.5, brier=float("nan")):
    return dict(table=table, dataset=dataset, label_scheme=scheme, feature_set=fset, classifier=clf, split=split,
                cv_mean=cv, cv_std=0.02, test_accuracy=test, baseline_accuracy=base, balanced_accuracy=test - 0.05,
                macro_f1=test - 0.1, brier=brier, n_train=800, n_test=200)


@pytest.fixture
def results() -> pd.DataFrame:
    rows = []
    for split, scheme, (i, metric) in itertools.product(
            ["grouped", "random"], ["category3", "robust_vs_fragile", "robust_vs_futile"], enumerate(SEVEN)):
        # tree better by CV on even metrics, kNN on odd ones; the test score is the other way round,
        # so a pick by test accuracy would show up.
        rows.append(_row("table1", "barrett", scheme, metric, "knn", split, 0.60 + 0.01 * (i % 2), 0.50))
        rows.append(_row("table1", "barrett", scheme, metric, "tree", split, 0.60 + 0.01 * (1 - i % 2), 0.40))
    for split, scheme, clf in itertools.product(["grouped", "random"], ["binary", "category3"], ["knn", "tree"]):
        rows.append(_row("table2", "combined", scheme, "seven", clf, split, 0.70, 0.68 if clf == "knn" else 0.66,
                         brier=0.2 if scheme == "binary" else float("nan")))
    for scheme in ["binary", "category3"]:
        rows.append(_row("beyond", "combined", scheme, "seven", "random_forest", "grouped", 0.80, 0.78, brier=0.15))
        rows.append(_row("beyond", "combined", scheme, "seven", "mlp", "grouped", 0.75, 0.90))
    return pd.DataFrame(rows)


def test_table1_carries_the_papers_numbers_beside_ours(results):
    t = table1(results, "barrett")
    assert len(t) == 7 * 3 * 2
    for c in ("paper_train_mean", "paper_train_std", "paper_test", "cv_mean", "cv_std", "test_accuracy",
              "baseline_accuracy", "balanced_accuracy", "macro_f1"):
        assert c in t.columns
    qa1 = t[(t["metric"] == "Q_A1") & (t["split"] == "grouped")].set_index("label_scheme")
    assert tuple(qa1.loc["category3", ["paper_train_mean", "paper_train_std", "paper_test"]]) == (0.67, 0.09, 0.68)
    assert tuple(qa1.loc["robust_vs_fragile", ["paper_train_mean", "paper_train_std", "paper_test"]]) == (
        0.92, 0.06, 0.85)
    # both 2-class readings get the paper's 2-class numbers, and say which reading they are
    assert qa1.loc["robust_vs_futile", "paper_test"] == 0.85
    assert "Futile" in qa1.loc["robust_vs_futile", "paper_column"]
    assert "Fragile" in qa1.loc["robust_vs_fragile", "paper_column"]
    for m, p in PAPER_TABLE1.items():
        assert t[(t["metric"] == m) & (t["label_scheme"] == "category3")]["paper_test"].eq(p[2]).all()
    assert t.loc[t["split"] == "random", "leaky"].all() and not t.loc[t["split"] == "grouped", "leaky"].any()


def test_table1_picks_the_paper_classifier_by_cv_not_by_test(results):
    t = table1(results).set_index(["label_scheme", "split", "metric"])
    assert t.loc[("category3", "grouped", "Q_A1"), "classifier"] == "tree"   # i = 0: tree better by CV
    assert t.loc[("category3", "grouped", "Q_B1"), "classifier"] == "knn"    # i = 1: kNN better by CV
    assert t.loc[("category3", "grouped", "Q_A1"), "test_accuracy"] == 0.40


def test_table2_carries_the_papers_numbers_beside_ours(results):
    t = table2(results, "combined")
    assert len(t) == 2 * 2 * 2
    knn_bin = t[(t["classifier"] == "knn") & (t["label_scheme"] == "binary") & (t["split"] == "grouped")].iloc[0]
    assert (knn_bin["paper_train_mean"], knn_bin["paper_train_std"], knn_bin["paper_test"]) == (0.74, 0.03, 0.71)
    tree_cat = t[(t["classifier"] == "tree") & (t["label_scheme"] == "category3")].iloc[0]
    assert (tree_cat["paper_train_mean"], tree_cat["paper_train_std"], tree_cat["paper_test"]) == PAPER_TABLE2[
        "tree"][3:]
    assert knn_bin["test_accuracy"] == 0.68
    assert t["label_scheme"].tolist()[:4] == ["binary"] * 4


def test_beyond_summary_names_the_best_and_its_margins(results):
    s = beyond_summary(results, paper_dataset="combined")
    s = s[(s["dataset"] == "combined") & (s["feature_set"] == "seven")].set_index("label_scheme")
    # random forest best by CV (0.80) even though the MLP tests higher: no test-set picking
    assert s.loc["binary", "classifier"] == "random_forest"
    assert s.loc["binary", "paper_classifier"] == "knn"   # kNN/tree tie on CV -> name order
    assert s.loc["binary", "margin_over_paper_classifiers"] == pytest.approx(0.78 - 0.68)
    assert s.loc["binary", "margin_over_baseline"] == pytest.approx(0.78 - 0.5)
    assert s.loc["binary", "paper_best_test"] == 0.71
    assert s.loc["category3", "paper_best_test"] == 0.76
    assert s.loc["binary", "brier"] == 0.15
    everything = beyond_summary(results)
    assert set(everything["split"]) == {"grouped"}  # the leaky split is never summarised
    assert set(everything["feature_set"]) == {"seven"}  # nor Table I's single metrics


def test_display_table_prints_mean_plus_minus_std_and_marks_leaky_rows(results):
    d = display_table(table2(results, "combined"))
    assert d["Train ± Std"].iloc[0] == "0.70 ± 0.02"
    assert d["Paper Train ± Std"].iloc[0] == "0.74 ± 0.03"
    assert d["Split"].str.contains("leaky").sum() == 4


def test_markdown_and_latex_writers_escape_and_align():
    df = pd.DataFrame({"Metric": ["Q_A1", "a|b"], "Train ± Std": ["0.67 ± 0.09", "0.50 ± 0.01"]})
    md = to_markdown(df).splitlines()
    assert md[0].startswith("| Metric") and set(md[1]) <= {"|", "-"}
    assert len({len(line) for line in md}) == 1
    assert "a\\|b" in md[3]
    tex = to_latex(df, caption="Table I", label="tab:t1")
    assert r"Q\_A1" in tex and r"0.67 $\pm$ 0.09" in tex and r"\label{tab:t1}" in tex
    assert tex.count(r"\\") == 3


def test_write_all_tables_writes_csv_markdown_and_latex(results, tmp_path):
    written = write_all_tables(results, tmp_path, table1_dataset="barrett", table2_dataset="combined")
    assert set(written) == {"table1", "table2", "summary"}
    for paths in written.values():
        assert sorted(p.suffix for p in paths) == [".csv", ".html", ".md", ".tex"]
        assert all(p.stat().st_size > 0 for p in paths)
    t1 = pd.read_csv(tmp_path / "table1.csv")
    assert {"paper_train_mean", "paper_train_std", "paper_test"} <= set(t1.columns)
    assert "0.67 ± 0.09" in (tmp_path / "table1.md").read_text()
    assert "0.74" in (tmp_path / "table2.tex").read_text()
    page = (tmp_path / "table1.html").read_text()
    assert page.count("<table") == 1 and "0.67 ± 0.09" in page and "Table I" in page
