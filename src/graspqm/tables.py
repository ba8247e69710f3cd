"""The paper's Tables I and II beside ours, and the beyond-the-paper summary.

Every function takes the *results frame*: one row per experiment, as
:func:`graspqm.learning.experiments.results_frame` (or :meth:`ExperimentResult.summary`) makes it,
so the tables can be rebuilt from the gathered CSV/Parquet of the model-selection
jobs without refitting anything.

The paper's numbers (docs/models.md) are hard-coded below and appear in columns whose
names start with ``paper_``. The paper does not say which classifier Table I used:
we report, per metric and label scheme, the better of its two classifiers (kNN, tree)
by CV accuracy on the training part (never by test accuracy).
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from .io import atomic_path, write_text
from .labels import SEVEN
from .learning.experiments import PAPER_CLASSIFIERS

#: Table I of the paper: metric -> (3-cat train mean, std, test, 2-class train mean, std, test).
PAPER_TABLE1: dict[str, tuple[float, float, float, float, float, float]] = {
    "Q_A1": (0.67, 0.09, 0.68, 0.92, 0.06, 0.85),
    "Q_B1": (0.55, 0.04, 0.56, 0.72, 0.10, 0.60),
    "Q_B2": (0.54, 0.04, 0.52, 0.61, 0.07, 0.63),
    "Q_B3": (0.53, 0.01, 0.48, 0.57, 0.10, 0.53),
    "Q_C2": (0.55, 0.03, 0.52, 0.62, 0.07, 0.53),
    "Q_D1": (0.72, 0.04, 0.73, 0.90, 0.05, 0.85),
    "Q_D2": (0.51, 0.02, 0.50, 0.65, 0.10, 0.60),
}
#: Table II of the paper: classifier -> (binary train mean, std, test, 3-cat train mean, std, test).
PAPER_TABLE2: dict[str, tuple[float, float, float, float, float, float]] = {
    "knn": (0.74, 0.03, 0.71, 0.74, 0.04, 0.74),
    "tree": (0.72, 0.05, 0.69, 0.76, 0.04, 0.76),
}
#: How the paper names its columns. Its 2-class column is headed "Robust vs. Fragile"
#: while the caption says "only Robust/Futile grasps": we compute both readings and
#: print the same paper numbers beside each.
PAPER_COLUMN = {
    "category3": "3-categories scale",
    "robust_vs_fragile": "2-class (header: Robust vs. Fragile)",
    "robust_vs_futile": "2-class (caption: only Robust/Futile)",
    "binary": "Binary Classification",
}
CLASSIFIER_NAMES = {
    "knn": "k-nearest neighbours", "tree": "classification tree", "random_forest": "random forest",
    "gradient_boosting": "gradient boosting", "svm": "SVM (RBF)", "logistic": "logistic regression",
    "mlp": "MLP",
}
OURS = ["classifier", "cv_mean", "cv_std", "test_accuracy", "baseline_accuracy", "balanced_accuracy", "macro_f1",
        "n_train", "n_test"]
PAPER = ["paper_train_mean", "paper_train_std", "paper_test"]


def _best_by_cv(df: pd.DataFrame, keys: Sequence[str]) -> pd.DataFrame:
    # Highest CV mean per key; ties broken by classifier name so the pick is stable.
    if df.empty:
        return df
    df = df.sort_values([*keys, "cv_mean", "classifier"], ascending=[True] * len(keys) + [False, True])
    return df.groupby(list(keys), sort=False, as_index=False).head(1).reset_index(drop=True)


def table1(results: pd.DataFrame, dataset: str | None = None) -> pd.DataFrame:
    """Table I: each metric alone, per label scheme and split, ours beside the paper's.

    Parameters
    ----------
    results : DataFrame
        The results frame (see module docs).
    dataset : str, optional
        Restrict to this dataset (the Barrett one); default: the rows tagged ``table1``.

    Returns
    -------
    DataFrame
        One row per (label_scheme, split, metric) with ``leaky``, :data:`OURS`,
        ``paper_column`` and :data:`PAPER` columns.
    """
    sel = results[results["feature_set"].isin(SEVEN) & results["classifier"].isin(PAPER_CLASSIFIERS)
                  & results["split"].isin(["grouped", "random"])]
    sel = sel[sel["dataset"] == dataset] if dataset is not None else sel[sel["table"] == "table1"]
    sel = sel[sel["label_scheme"].isin(["category3", "robust_vs_fragile", "robust_vs_futile"])]
    best = _best_by_cv(sel, ["label_scheme", "split", "feature_set"]).rename(columns={"feature_set": "metric"})
    rows = []
    for _, r in best.iterrows():
        p = PAPER_TABLE1[r["metric"]]
        paper = p[:3] if r["label_scheme"] == "category3" else p[3:]
        rows.append({"dataset": r["dataset"], "label_scheme": r["label_scheme"], "split": r["split"],
                     "leaky": r["split"] == "random", "metric": r["metric"], **{k: r[k] for k in OURS},
                     "paper_column": PAPER_COLUMN[r["label_scheme"]], **dict(zip(PAPER, paper))})
    out = pd.DataFrame(rows, columns=["dataset", "label_scheme", "split", "leaky", "metric", *OURS, "paper_column",
                                      *PAPER])
    return _order(out, ["label_scheme", "split", "metric"],
                  {"label_scheme": ["category3", "robust_vs_fragile", "robust_vs_futile"],
                   "split": ["grouped", "random"], "metric": list(SEVEN)})


def table2(results: pd.DataFrame, dataset: str | None = None) -> pd.DataFrame:
    """Table II: all seven metrics, the paper's two classifiers, binary and 3-category.

    Parameters
    ----------
    results : DataFrame
        The results frame.
    dataset : str, optional
        Restrict to this dataset (the combined one); default: the rows tagged ``table2``.

    Returns
    -------
    DataFrame
        One row per (label_scheme, split, classifier) with :data:`OURS`, ``paper_column``
        and :data:`PAPER` columns.
    """
    sel = results[(results["feature_set"] == "seven") & results["classifier"].isin(PAPER_CLASSIFIERS)
                  & results["split"].isin(["grouped", "random"]) & results["label_scheme"].isin(["binary",
                                                                                                 "category3"])]
    sel = sel[sel["dataset"] == dataset] if dataset is not None else sel[sel["table"] == "table2"]
    rows = []
    for _, r in sel.iterrows():
        p = PAPER_TABLE2[r["classifier"]]
        paper = p[:3] if r["label_scheme"] == "binary" else p[3:]
        rows.append({"dataset": r["dataset"], "label_scheme": r["label_scheme"], "split": r["split"],
                     "leaky": r["split"] == "random", **{k: r[k] for k in OURS},
                     "paper_column": PAPER_COLUMN[r["label_scheme"]], **dict(zip(PAPER, paper))})
    out = pd.DataFrame(rows, columns=["dataset", "label_scheme", "split", "leaky", *OURS, "paper_column", *PAPER])
    return _order(out, ["label_scheme", "split", "classifier"],
                  {"label_scheme": ["binary", "category3"], "split": ["grouped", "random"],
                   "classifier": list(PAPER_CLASSIFIERS)})


def beyond_summary(results: pd.DataFrame, paper_dataset: str | None = None,
                   feature_sets: Sequence[str] = ("seven", "extended")) -> pd.DataFrame:
    """Best classifier per (dataset, label scheme, feature set, split), and its margins.

    Selection is by CV accuracy on the training part; margins are on test accuracy:
    over the better (by CV) of our runs of the paper's two classifiers on the same
    data, and over the majority baseline. For ``paper_dataset`` with the seven
    metrics, ``paper_best_test`` is the paper's own best Table II test accuracy.
    Only honest splits (grouped, leave-one-object-out) and the combined
    ``feature_sets`` (not Table I's single metrics) are summarised.
    """
    sel = results[results["split"].isin(["grouped", "logo"]) & results["feature_set"].isin(feature_sets)]
    keys = ["dataset", "label_scheme", "feature_set", "split"]
    best = _best_by_cv(sel, keys)
    paper = _best_by_cv(sel[sel["classifier"].isin(PAPER_CLASSIFIERS)], keys)
    paper = paper[[*keys, "classifier", "test_accuracy"]].rename(
        columns={"classifier": "paper_classifier", "test_accuracy": "paper_classifier_test"})
    out = best[[*keys, "classifier", "cv_mean", "cv_std", "test_accuracy", "balanced_accuracy", "macro_f1",
                "baseline_accuracy", "brier"]].merge(paper, on=keys, how="left")
    out["margin_over_paper_classifiers"] = out["test_accuracy"] - out["paper_classifier_test"]
    out["margin_over_baseline"] = out["test_accuracy"] - out["baseline_accuracy"]
    col = {"binary": 2, "category3": 5}
    out["paper_best_test"] = [
        max(PAPER_TABLE2[c][col[s]] for c in PAPER_TABLE2)
        if (paper_dataset is not None and d == paper_dataset and f == "seven" and s in col) else np.nan
        for d, s, f in zip(out["dataset"], out["label_scheme"], out["feature_set"])]
    return _order(out, keys, {"split": ["grouped", "logo"]})


def _order(df: pd.DataFrame, keys: Sequence[str], orders: dict[str, list]) -> pd.DataFrame:
    if df.empty:
        return df.reset_index(drop=True)
    sort = df.copy()
    for k in keys:
        if k in orders:
            rank = {v: i for i, v in enumerate(orders[k])}
            sort[f"_{k}"] = sort[k].map(lambda v, rank=rank: rank.get(v, len(rank)))
        else:
            sort[f"_{k}"] = sort[k]
    sort = sort.sort_values([f"_{k}" for k in keys], kind="stable")
    return df.loc[sort.index].reset_index(drop=True)


# --------------------------------------------------------------------------- formatting


def _pm(mean, std) -> str:
    return "" if pd.isna(mean) else f"{mean:.2f} ± {std:.2f}"


def _f(v) -> str:
    return "" if pd.isna(v) else f"{v:.2f}"


def display_table(df: pd.DataFrame) -> pd.DataFrame:
    """A table of :func:`table1`/:func:`table2` as the paper prints it: text cells, ``mean ± std``."""
    out = pd.DataFrame()
    if "metric" in df.columns:
        out["Metric"] = df["metric"]
    out["Labels"] = df["label_scheme"]
    out["Split"] = np.where(df["leaky"], df["split"] + " (leaky)", df["split"])
    out["Classifier"] = df["classifier"].map(lambda c: CLASSIFIER_NAMES.get(c, c))
    out["Train ± Std"] = [_pm(m, s) for m, s in zip(df["cv_mean"], df["cv_std"])]
    out["Test"] = df["test_accuracy"].map(_f)
    out["Baseline"] = df["baseline_accuracy"].map(_f)
    out["Bal. acc."] = df["balanced_accuracy"].map(_f)
    out["Macro-F1"] = df["macro_f1"].map(_f)
    out["Paper Train ± Std"] = [_pm(m, s) for m, s in zip(df["paper_train_mean"], df["paper_train_std"])]
    out["Paper Test"] = df["paper_test"].map(_f)
    return out


def display_summary(df: pd.DataFrame) -> pd.DataFrame:
    """The beyond-the-paper summary with text cells."""
    out = pd.DataFrame({
        "Dataset": df["dataset"], "Labels": df["label_scheme"], "Features": df["feature_set"], "Split": df["split"],
        "Best": df["classifier"].map(lambda c: CLASSIFIER_NAMES.get(c, c)),
        "Train ± Std": [_pm(m, s) for m, s in zip(df["cv_mean"], df["cv_std"])],
        "Test": df["test_accuracy"].map(_f), "Bal. acc.": df["balanced_accuracy"].map(_f),
        "Macro-F1": df["macro_f1"].map(_f), "Brier": df["brier"].map(lambda v: "" if pd.isna(v) else f"{v:.3f}"),
        "vs kNN/tree": df["margin_over_paper_classifiers"].map(lambda v: "" if pd.isna(v) else f"{v:+.2f}"),
        "vs baseline": df["margin_over_baseline"].map(lambda v: "" if pd.isna(v) else f"{v:+.2f}"),
        "Paper best test": df["paper_best_test"].map(_f),
    })
    return out


def to_markdown(df: pd.DataFrame) -> str:
    """A GitHub-flavoured Markdown table of text cells (no dependency on ``tabulate``)."""
    cells = [[str(c) for c in df.columns]] + [[_md_escape(v) for v in row] for row in df.itertuples(index=False)]
    widths = [max(len(r[j]) for r in cells) for j in range(len(df.columns))]
    line = lambda r: "| " + " | ".join(c.ljust(w) for c, w in zip(r, widths)) + " |"  # noqa: E731
    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return "\n".join([line(cells[0]), sep, *map(line, cells[1:])]) + "\n"


def markdown_table(df: pd.DataFrame) -> str:
    """A GitHub-flavoured markdown table of ``df`` as it is (numbers right-aligned, cells unpadded)."""
    cols = [str(c) for c in df.columns]
    num = [pd.api.types.is_numeric_dtype(df[c]) for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |",
             "|" + "|".join("---:" if n else "---" for n in num) + "|"]
    for row in df.itertuples(index=False):
        lines.append("| " + " | ".join(str(v) for v in row) + " |")
    return "\n".join(lines)


def _md_escape(v) -> str:
    return ("" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v)).replace("|", "\\|")


_TEX = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{",
        "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}", "±": r"$\pm$"}


def _tex(v) -> str:
    return "".join(_TEX.get(ch, ch) for ch in ("" if v is None else str(v)))


def to_latex(df: pd.DataFrame, caption: str = "", label: str = "") -> str:
    """A ``table``/``tabular`` of text cells, escaped for LaTeX (no dependency on jinja2)."""
    cols = "l" * len(df.columns)
    lines = [r"\begin{table}[htbp]", r"\centering"]
    if caption:
        lines.append(rf"\caption{{{_tex(caption)}}}")
    if label:
        lines.append(rf"\label{{{label}}}")
    lines += [rf"\begin{{tabular}}{{{cols}}}", r"\hline", " & ".join(_tex(c) for c in df.columns) + r" \\ \hline"]
    lines += [" & ".join(_tex(v) for v in row) + r" \\" for row in df.itertuples(index=False)]
    lines += [r"\hline", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


#: Style of the HTML tables (the report shows them in its page).
HTML_STYLE = ("<style>body{font-family:sans-serif;font-size:13px}table{border-collapse:collapse}"
              "th,td{border:1px solid #ccc;padding:2px 6px;text-align:right}"
              "th{background:#f0f0f0}td:first-child,th:first-child{text-align:left}</style>")


def to_html_page(sections: Sequence[tuple[str, pd.DataFrame]], title: str = "") -> str:
    """A small self-contained HTML page: an optional title, then each ``(heading, table)``."""
    import html

    parts = ["<!DOCTYPE html><html><head><meta charset=\"utf-8\">", HTML_STYLE, "</head><body>"]
    if title:
        parts.append(f"<h3>{html.escape(title)}</h3>")
    for heading, df in sections:
        if heading:
            parts.append(f"<h4>{html.escape(heading)}</h4>")
        parts.append(df.to_html(index=False, border=0, na_rep="", escape=True) if len(df) else "<p>(none)</p>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_table(numbers: pd.DataFrame, display: pd.DataFrame, stem: str | os.PathLike, caption: str = "",
                label: str = "") -> list[Path]:
    """Write ``<stem>.csv`` (numbers), ``<stem>.md``, ``<stem>.tex`` and ``<stem>.html`` (display), atomically.

    Returns
    -------
    list of Path
        The four files written.
    """
    stem = Path(stem)
    paths = [stem.with_suffix(".csv"), stem.with_suffix(".md"), stem.with_suffix(".tex"), stem.with_suffix(".html")]
    write_text(numbers.to_csv(index=False), paths[0])
    md = (f"**{caption}**\n\n" if caption else "") + to_markdown(display)
    write_text(md, paths[1])
    write_text(to_latex(display, caption=caption, label=label), paths[2])
    write_text(to_html_page([("", display)], caption), paths[3])
    return paths


def write_all_tables(results: pd.DataFrame, out_dir: str | os.PathLike, table1_dataset: str | None = None,
                     table2_dataset: str | None = None) -> dict[str, list[Path]]:
    """Tables I, II and the summary as CSV, Markdown, LaTeX and HTML under ``out_dir``.

    Files: ``table1.*``, ``table2.*``, ``summary.*``.
    """
    out_dir = Path(out_dir)
    t1, t2 = table1(results, table1_dataset), table2(results, table2_dataset)
    summ = beyond_summary(results, paper_dataset=table2_dataset)
    return {
        "table1": write_table(t1, display_table(t1), out_dir / "table1",
                              "Table I: each quality metric alone (ours beside the paper's)", "tab:table1"),
        "table2": write_table(t2, display_table(t2), out_dir / "table2",
                              "Table II: all seven metrics, both hands combined (ours beside the paper's)",
                              "tab:table2"),
        "summary": write_table(summ, display_summary(summ), out_dir / "summary",
                               "Beyond the paper: best classifier per dataset, labels, features, split",
                               "tab:summary"),
    }


#: The confusion matrices the report shows: (file stem, which models).
CONFUSIONS = ("paper_binary", "paper_category3", "best_binary", "best_category3")


def write_confusions(results: pd.DataFrame, out_dir, table2_dataset=None) -> dict[str, Path]:
    """Confusion matrices (true labels as rows) of the paper's best Table II model and of the
    best model overall, per scheme, on ``table2_dataset`` with a grouped split:
    ``confusion_{paper,best}_{binary,category3}.csv`` (an empty file where none ran)."""
    out: dict[str, Path] = {}
    grouped = results[(results["split"] == "grouped") & results["feature_set"].isin(["seven", "extended"])]
    if table2_dataset is not None:
        grouped = grouped[grouped["dataset"] == table2_dataset]
    for stem in CONFUSIONS:
        kind, scheme = stem.split("_", 1)
        sel = grouped[grouped["label_scheme"] == scheme]
        if kind == "paper":
            sel = sel[sel["classifier"].isin(["knn", "tree"]) & (sel["feature_set"] == "seven")]
        path = Path(out_dir) / f"confusion_{stem}.csv"
        with atomic_path(path) as tmp:
            if len(sel) and "confusion" in sel:
                best = _best_by_cv(sel, ["label_scheme"]).iloc[0]
                cm = pd.read_json(io.StringIO(best["confusion"]), orient="split")
                cm.index.name = f"{best['classifier']} ({best['feature_set']})"
                cm.to_csv(tmp)
            else:
                tmp.write_text("")
        out[stem] = path
    return out
