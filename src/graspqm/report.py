"""The report's figures of the study.

Every figure function takes plain DataFrames (the tables of the stages, columns
documented per function), draws with matplotlib's object API (``Figure``, no pyplot
state, the Agg canvas, so it runs headless and in parallel) and writes the file
atomically. Columns are selected by name; a missing one raises
:class:`~graspqm.errors.InputError` naming it.

Colours are the same in every figure and in the grasp renders
(:mod:`graspqm.render`): Robust green, Fragile amber, Futile red; Stable shares
Robust's green and Unstable Futile's red.

:func:`graspqm.stages.report.run_plot_figures` maps named input files to named outputs (the
workflow's ``plot_figures`` rule); the run summary's counts are :mod:`graspqm.summary`.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Iterator

import numpy as np
import pandas as pd

from .errors import InputError
from .io import atomic_path, read_csv
from .labels import CATEGORIES, OUTCOMES, SEVEN, SEVEN_NORM  # noqa: F401 (SEVEN re-exported)
from .labels import wilson_interval  # noqa: F401 (one Wilson interval: the datasets' and the figures')
from .palette import CATEGORY_COLOURS, HAND_COLOURS, OURS_COLOURS, PAPER_COLOURS, hex_to_rgb  # noqa: F401

log = logging.getLogger(__name__)


#: The order figures and tables list failure modes in (others follow, alphabetically); the vocabulary
#: itself is graspqm.outcomes.FAILURE_MODES.
MODE_ORDER: tuple[str, ...] = (
    "approach_collision", "object_moved_before_grasp", "dropped_while_closing", "slipped_during_lift",
    "dropped_during_hold", "unstable_simulation",
)


# ----------------------------------------------------------------------------- helpers


@contextlib.contextmanager
def style() -> Iterator[None]:
    """The report's matplotlib style (small type, light grid, no top/right spines)."""
    import matplotlib

    with matplotlib.rc_context({
        "font.size": 8, "axes.titlesize": 9, "axes.labelsize": 8, "legend.fontsize": 7,
        "xtick.labelsize": 7, "ytick.labelsize": 7, "axes.spines.top": False, "axes.spines.right": False,
        "axes.grid": True, "grid.color": "#e6e6e6", "grid.linewidth": 0.6, "axes.axisbelow": True,
        "figure.facecolor": "white", "savefig.facecolor": "white",
    }):
        yield


def save_figure(fig, path: str | os.PathLike, dpi: int = 130) -> Path:
    """Save a matplotlib Figure atomically; the format comes from ``path``'s suffix."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi)
    return path


def _figure(w: float, h: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(w, h), layout="constrained")


def require(df: pd.DataFrame, columns: Sequence[str], source: str) -> None:
    """Raise InputError naming the missing columns of ``df`` (``source`` names the table)."""
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise InputError(source, f"missing column(s) {missing}; have {list(df.columns)}", key="columns")


def pick_column(df: pd.DataFrame, names: Sequence[str], source: str, what: str) -> str:
    """The first of ``names`` that is a column of ``df``; InputError naming them all otherwise."""
    for n in names:
        if n in df.columns:
            return n
    raise InputError(source, f"no {what} column: expected one of {list(names)}; have {list(df.columns)}",
                     key="columns")


def _note(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="#555555")
    ax.set_xticks([])
    ax.set_yticks([])


def _pair_labels(df: pd.DataFrame) -> list[str]:
    return [f"{h}\n{o}" for h, o in zip(df["hand"], df["object"])]


def _legend_patches(labels: Sequence[str], colours: Sequence[str]):
    from matplotlib.patches import Patch

    return [Patch(facecolor=c, label=l) for l, c in zip(labels, colours)]


# ----------------------------------------------------------------------------- figures


def plot_metric_distributions(dataset: pd.DataFrame, path: str | os.PathLike,
                              metrics: Sequence[str] = SEVEN_NORM, per: str = "grasp",
                              source: str = "dataset") -> Path:
    """Violins of each normalised metric by category, one row of panels per hand.

    Parameters
    ----------
    dataset : DataFrame
        Per-execution rows with ``grasp_id``, ``hand``, ``category`` and the ``metrics`` columns.
    path : path of the figure
    metrics : column names, one panel column each
    per : ``"grasp"`` (one value per candidate: executions of a candidate share its
        metrics, so counting each execution would weigh candidates by their trials)
        or ``"execution"``.
    source : name of the table for error messages
    """
    require(dataset, ["hand", "category", *metrics] + (["grasp_id"] if per == "grasp" else []), source)
    df = dataset.drop_duplicates("grasp_id") if per == "grasp" else dataset
    hands = sorted(df["hand"].unique())
    with style():
        fig = _figure(1.55 * len(metrics) + 0.5, 1.9 * max(len(hands), 1) + 0.6)
        axes = fig.subplots(max(len(hands), 1), len(metrics), squeeze=False, sharey=True)
        for i, hand in enumerate(hands or ["(no rows)"]):
            sub = df[df["hand"] == hand]
            for j, m in enumerate(metrics):
                ax = axes[i, j]
                ax.set_ylim(-0.05, 1.05)
                ax.set_xticks(range(len(CATEGORIES)), [c[:3] for c in CATEGORIES])
                for k, cat in enumerate(CATEGORIES):
                    vals = sub.loc[sub["category"] == cat, m].dropna().to_numpy(dtype=float)
                    colour = CATEGORY_COLOURS[cat]
                    if len(vals) >= 2 and np.ptp(vals) > 0:
                        parts = ax.violinplot([vals], positions=[k], widths=0.8, showextrema=False)
                        for b in parts["bodies"]:
                            b.set_facecolor(colour)
                            b.set_edgecolor(colour)
                            b.set_alpha(0.55)
                    if len(vals):
                        q1, med, q3 = np.percentile(vals, [25, 50, 75])
                        ax.vlines(k, q1, q3, color=colour, lw=3)
                        ax.scatter([k], [med], color="white", edgecolor=colour, s=14, zorder=3)
                if i == 0:
                    ax.set_title(m.replace("_norm", ""))
                if j == 0:
                    ax.set_ylabel(f"{hand}\nnormalised value")
        fig.legend(handles=_legend_patches([c.capitalize() for c in CATEGORIES],
                                           [CATEGORY_COLOURS[c] for c in CATEGORIES]),
                   loc="outside lower center", ncol=3, frameon=False)
        fig.suptitle(f"Normalised metrics by category (one value per {per})")
        return save_figure(fig, path)


def plot_correlation(correlations: Mapping[str, pd.DataFrame], path: str | os.PathLike) -> Path:
    """Annotated heatmaps of the metric correlation matrix, one panel per hand.

    Parameters
    ----------
    correlations : mapping of hand -> DataFrame
        Square matrix (Spearman), metric names as index and columns, values in [-1, 1].
    path : path of the figure
    """
    if not correlations:
        raise InputError(None, "no correlation matrices given", key="correlations")
    hands = list(correlations)
    with style():
        n = max(len(correlations[h]) for h in hands)
        fig = _figure(0.45 * n * len(hands) + 1.6 * len(hands) + 0.6, 0.45 * n + 1.4)
        axes = fig.subplots(1, len(hands), squeeze=False)[0]
        im = None
        for ax, hand in zip(axes, hands):
            c = correlations[hand]
            if list(c.index) != list(c.columns):
                raise InputError(hand, f"correlation matrix is not square with matching names: index "
                                 f"{list(c.index)}, columns {list(c.columns)}", key="correlation")
            v = c.to_numpy(dtype=float)
            im = ax.imshow(v, cmap="RdBu_r", vmin=-1, vmax=1)
            ax.grid(False)
            names = [str(x).replace("_norm", "") for x in c.columns]
            ax.set_xticks(range(len(names)), names, rotation=60, ha="right")
            ax.set_yticks(range(len(names)), names)
            for (a, b), x in np.ndenumerate(v):
                if np.isfinite(x):
                    ax.text(b, a, f"{x:.2f}", ha="center", va="center", fontsize=6,
                            color="white" if abs(x) > 0.6 else "black")
            ax.set_title(hand)
        fig.colorbar(im, ax=list(axes), shrink=0.8, label="Spearman correlation")
        return save_figure(fig, path)


def _category_counts(dataset: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(clusters, executions) per (hand, object) x category."""
    keys = ["hand", "object"]
    ex = dataset.groupby(keys)["category"].value_counts().unstack(fill_value=0)
    cl = dataset.drop_duplicates("grasp_id").groupby(keys)["category"].value_counts().unstack(fill_value=0)
    ex = ex.reindex(columns=list(CATEGORIES), fill_value=0)
    cl = cl.reindex(columns=list(CATEGORIES), fill_value=0).reindex(ex.index, fill_value=0)
    return cl.reset_index(), ex.reset_index()


def plot_label_counts(dataset: pd.DataFrame, path: str | os.PathLike, source: str = "dataset") -> Path:
    """Stacked bars of Robust / Fragile / Futile per hand and object: candidates (clusters) and executions.

    Parameters
    ----------
    dataset : DataFrame
        Per-execution rows with ``grasp_id``, ``hand``, ``object``, ``category``.
    """
    require(dataset, ["grasp_id", "hand", "object", "category"], source)
    cl, ex = _category_counts(dataset)
    with style():
        fig = _figure(max(4.0, 0.55 * len(ex) + 2.5), 5.2)
        axes = fig.subplots(2, 1, sharex=True)
        for ax, table, what in ((axes[0], cl, "candidates (clusters)"), (axes[1], ex, "executions")):
            bottom = np.zeros(len(table))
            x = np.arange(len(table))
            for cat in CATEGORIES:
                v = table[cat].to_numpy(dtype=float) if len(table) else np.zeros(0)
                ax.bar(x, v, bottom=bottom, color=CATEGORY_COLOURS[cat], label=cat.capitalize(), width=0.7)
                bottom += v
            ax.set_ylabel(what)
            if len(table) == 0:
                _note(ax, "no labelled executions")
        axes[1].set_xticks(np.arange(len(ex)), _pair_labels(ex), rotation=45, ha="right")
        fig.legend(handles=_legend_patches([c.capitalize() for c in CATEGORIES],
                                           [CATEGORY_COLOURS[c] for c in CATEGORIES]),
                   loc="outside lower center", ncol=3, frameon=False)
        fig.suptitle("Labels per hand and object")
        return save_figure(fig, path)


def _mode_order(modes: Sequence[str]) -> list[str]:
    known = [m for m in MODE_ORDER if m in modes]
    return known + sorted(m for m in modes if m not in MODE_ORDER)


def _mode_colours(modes: Sequence[str]) -> dict[str, str]:
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    # skip tab10's green and red (indices 2, 3): they mean Robust and Futile here
    palette = [matplotlib.colors.to_hex(cmap(i)) for i in (0, 1, 4, 5, 6, 7, 8, 9)]
    order = list(MODE_ORDER) + sorted(m for m in modes if m not in MODE_ORDER)
    return {m: palette[order.index(m) % len(palette)] for m in modes}


def plot_failure_modes(executions: pd.DataFrame, path: str | os.PathLike, source: str = "executions") -> Path:
    """Stacked bars of executions by failure mode per hand and object: excluded ones, and unstable ones.

    Parameters
    ----------
    executions : DataFrame
        ``hand``, ``object``, ``outcome`` (stable/unstable/excluded), ``failure_mode``
        (empty for stable executions).
    """
    require(executions, ["hand", "object", "outcome", "failure_mode"], source)
    ex = executions.assign(failure_mode=executions["failure_mode"].fillna("").astype(str)
                           .replace("", "unspecified"))
    pairs = ex[["hand", "object"]].drop_duplicates().sort_values(["hand", "object"]).reset_index(drop=True)
    modes = _mode_order(sorted(ex.loc[ex["outcome"] != "stable", "failure_mode"].unique()))
    colours = _mode_colours(modes)
    with style():
        fig = _figure(max(4.5, 0.55 * len(pairs) + 3.5), 5.2)
        axes = fig.subplots(2, 1, sharex=True)
        for ax, outcome in zip(axes, ("excluded", "unstable")):
            sub = ex[ex["outcome"] == outcome]
            counts = (sub.groupby(["hand", "object", "failure_mode"]).size().unstack(fill_value=0)
                      .reindex(pd.MultiIndex.from_frame(pairs), fill_value=0))
            x = np.arange(len(pairs))
            bottom = np.zeros(len(pairs))
            for m in modes:
                if m not in counts.columns:
                    continue
                v = counts[m].to_numpy(dtype=float)
                ax.bar(x, v, bottom=bottom, color=colours[m], label=m.replace("_", " "), width=0.7)
                bottom += v
            ax.set_ylabel(f"{outcome} executions")
            if sub.empty:
                ax.text(0.5, 0.5, f"no {outcome} executions", ha="center", va="center", transform=ax.transAxes,
                        color="#555555")
        axes[1].set_xticks(np.arange(len(pairs)), _pair_labels(pairs), rotation=45, ha="right")
        handles = {l: h for ax in axes for h, l in zip(*ax.get_legend_handles_labels())}
        if handles:
            fig.legend(list(handles.values()), list(handles), loc="outside right upper", frameon=False,
                       title="failure mode")
        fig.suptitle("Executions by failure mode")
        return save_figure(fig, path)


def read_confusion(path: str | os.PathLike) -> pd.DataFrame:
    """A confusion matrix CSV (true labels as rows, predicted as columns, first column the index)."""
    try:
        df = read_csv(path, index_col=0)
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    if df.shape[0] != df.shape[1] or df.shape[0] == 0:
        raise InputError(path, f"expected a square label x label table, got shape {df.shape}", key="confusion")
    return df


def plot_confusion_matrices(confusions: Mapping[str, pd.DataFrame], path: str | os.PathLike) -> Path:
    """Confusion matrices, one panel each: colour = share of the true class, text = count and share.

    Parameters
    ----------
    confusions : mapping of title -> DataFrame
        Square counts, true labels as index, predicted labels as columns.
    """
    if not confusions:
        raise InputError(None, "no confusion matrices given", key="confusions")
    titles = list(confusions)
    ncol = min(3, len(titles))
    nrow = math.ceil(len(titles) / ncol)
    with style():
        fig = _figure(3.0 * ncol + 0.6, 2.9 * nrow + 0.3)
        axes = fig.subplots(nrow, ncol, squeeze=False)
        for ax in axes.ravel()[len(titles):]:
            ax.set_axis_off()
        for ax, t in zip(axes.ravel(), titles):
            cm = confusions[t]
            v = cm.to_numpy(dtype=float)
            with np.errstate(invalid="ignore", divide="ignore"):
                share = v / v.sum(axis=1, keepdims=True)
            ax.imshow(np.nan_to_num(share), cmap="Blues", vmin=0, vmax=1)
            ax.grid(False)
            labels = [str(x) for x in cm.columns]
            ax.set_xticks(range(len(labels)), labels)
            ax.set_yticks(range(len(cm.index)), [str(x) for x in cm.index])
            for tl in [*ax.get_xticklabels(), *ax.get_yticklabels()]:
                tl.set_color(CATEGORY_COLOURS.get(tl.get_text(), "black"))
            for (a, b), x in np.ndenumerate(v):
                s = share[a, b]
                ax.text(b, a, f"{int(x)}\n{s:.0%}" if np.isfinite(s) else f"{int(x)}", ha="center", va="center",
                        fontsize=7, color="white" if np.isfinite(s) and s > 0.55 else "black")
            acc = np.trace(v) / v.sum() if v.sum() else float("nan")
            ax.set_title(f"{t}\naccuracy {acc:.2f}", fontsize=8)
            ax.set_xlabel("predicted")
            ax.set_ylabel("true")
        return save_figure(fig, path)


def plot_paper_comparison(table: pd.DataFrame, path: str | os.PathLike, group: str | None = None,
                          title: str = "", source: str = "table") -> Path:
    """Our accuracies beside the paper's: grouped bars per metric (Table I) or classifier (Table II).

    One panel per label scheme (and per split or dataset when the table has several). In each
    group four bars: our CV mean (error bar: CV std), our test accuracy, the paper's
    train accuracy (error bar: its std) and its test accuracy. Missing paper values
    (our extra experiments) leave their bars out.

    Parameters
    ----------
    table : DataFrame
        Columns: the group (``metric``, ``feature_set`` or ``classifier``, or
        ``group``), ``label_scheme`` (or ``scheme``), ``cv_mean``, ``cv_std``,
        ``test_accuracy``, ``paper_train`` (or ``paper_train_mean``, as
        :mod:`graspqm.tables` writes it), ``paper_train_std``, ``paper_test``;
        optionally ``split`` and ``dataset``.
    path : path of the figure
    group : str, optional
        The group column; by default the first of metric, feature_set, classifier present.
    title : str
    source : name of the table for error messages
    """
    g = group or pick_column(table, ("metric", "feature_set", "classifier"), source, "metric or classifier")
    scheme = pick_column(table, ("label_scheme", "scheme"), source, "label scheme")
    paper_train = pick_column(table, ("paper_train", "paper_train_mean"), source, "paper train accuracy")
    require(table, [g, "cv_mean", "cv_std", "test_accuracy", "paper_train_std", "paper_test"], source)
    panel_cols = [scheme] + [c for c in ("split", "dataset") if c in table.columns and table[c].nunique() > 1]
    panels = table[panel_cols].drop_duplicates().to_records(index=False).tolist()
    if not panels:
        # every experiment of the table was skipped for too little data (a tiny study): say so in the figure
        with style():
            fig = _figure(5.0, 1.6)
            ax = fig.subplots()
            ax.set_axis_off()
            ax.text(0.5, 0.5, f"{title}\nno experiment had enough data ({source} is empty)", ha="center",
                    va="center", transform=ax.transAxes)
            return save_figure(fig, path)
    with style():
        groups_all = list(dict.fromkeys(table[g].astype(str)))
        fig = _figure(max(4.0, 0.75 * len(groups_all) + 1.5) * min(2, len(panels)),
                      2.8 * math.ceil(len(panels) / 2) + 0.6)
        ncol = min(2, len(panels))
        axes = fig.subplots(math.ceil(len(panels) / ncol), ncol, squeeze=False)
        for ax in axes.ravel()[len(panels):]:
            ax.set_axis_off()
        w = 0.2
        for ax, key in zip(axes.ravel(), panels):
            mask = np.ones(len(table), dtype=bool)
            for c, v in zip(panel_cols, key):
                mask &= (table[c] == v).to_numpy()
            sub = table[mask]
            dup = sub[g].duplicated()
            if dup.any():
                raise InputError(source, f"several rows for {g} {sorted(set(sub.loc[dup, g]))} in panel "
                                 f"{dict(zip(panel_cols, key))}; filter the table first", key=g)
            sub = sub.set_index(sub[g].astype(str)).reindex([x for x in groups_all if x in set(sub[g].astype(str))])
            x = np.arange(len(sub))
            bars = [
                ("ours: CV", sub["cv_mean"], sub["cv_std"], OURS_COLOURS[0]),
                ("ours: test", sub["test_accuracy"], None, OURS_COLOURS[1]),
                ("paper: train", sub[paper_train], sub["paper_train_std"], PAPER_COLOURS[0]),
                ("paper: test", sub["paper_test"], None, PAPER_COLOURS[1]),
            ]
            for k, (label, h, err, colour) in enumerate(bars):
                h = pd.to_numeric(h, errors="coerce").to_numpy(dtype=float)
                ok = np.isfinite(h)  # no paper value (our extra experiments): no bar
                e = None if err is None else np.nan_to_num(pd.to_numeric(err, errors="coerce").to_numpy(dtype=float))
                ax.bar(x[ok] + (k - 1.5) * w, h[ok], w, color=colour, label=label,
                       yerr=None if e is None else e[ok], error_kw=dict(lw=0.8, capsize=2))
            tilt = len(sub) > 4
            ax.set_xticks(x, list(sub.index), rotation=30 if tilt else 0, ha="right" if tilt else "center")
            ax.set_ylim(0, 1.05)
            ax.set_ylabel("accuracy")
            leaky = "leaky" in sub.columns and len(sub) and sub["leaky"].astype(bool).all()
            ax.set_title(" / ".join(str(v) for v in key) + (" (leaky split)" if leaky else ""))
        handles, labels = axes.ravel()[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=4, frameon=False)
        if title:
            fig.suptitle(title)
        return save_figure(fig, path)


def plot_metric_auc(auc: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Each metric's ROC AUC against the outcome, on the planned and on the realised grasp, per hand.

    ``auc``: :func:`graspqm.realised.metric_success_auc`. A bar above 0.5 means higher
    values go with held grasps; the distance between a hand's two bars is what the
    physics changed about the grasp the metric describes.
    """
    require(auc, ["hand", "metric", "auc_planned", "auc_realised"], "metric_success_auc")
    hands = sorted(auc["hand"].unique())
    with style():
        fig = _figure(4.2 * max(len(hands), 1), 3.2)
        axes = fig.subplots(1, max(len(hands), 1), squeeze=False, sharey=True)[0]
        for ax, hand in zip(axes, hands):
            g = auc[auc["hand"] == hand].set_index("metric").reindex(list(SEVEN))
            x = np.arange(len(g))
            ax.bar(x - 0.2, g["auc_planned"], 0.4, color=OURS_COLOURS[0], label="planned grasp")
            ax.bar(x + 0.2, g["auc_realised"], 0.4, color=OURS_COLOURS[1], label="realised grasp")
            ax.axhline(0.5, color="#808080", lw=0.8, ls="--")
            ax.set_xticks(x, list(g.index), rotation=45)
            n = int(g["executions"].max()) if len(g) else 0
            ax.set_title(f"{hand} ({n} nominal executions)")
            ax.set_ylim(0.0, 1.0)
        axes[0].set_ylabel("ROC AUC vs stable")
        axes[0].legend(loc="lower left", fontsize=8)
        return save_figure(fig, path)


def success_rates(executions: pd.DataFrame, source: str = "executions") -> pd.DataFrame:
    """Per (hand, object): stable, unstable, excluded counts, success rate over non-excluded, Wilson 95 % bounds."""
    require(executions, ["hand", "object", "outcome"], source)
    c = (executions.groupby(["hand", "object"])["outcome"].value_counts().unstack(fill_value=0)
         .reindex(columns=list(OUTCOMES), fill_value=0))
    c["voting"] = c["stable"] + c["unstable"]
    with np.errstate(invalid="ignore", divide="ignore"):
        c["success_rate"] = c["stable"] / c["voting"]
    c["lower"], c["upper"] = wilson_interval(c["stable"], c["voting"])
    return c.reset_index()


def plot_success_rates(executions: pd.DataFrame, path: str | os.PathLike, source: str = "executions") -> Path:
    """Success rate (stable over non-excluded executions) per object, a bar per hand, Wilson 95 % intervals."""
    rates = success_rates(executions, source)
    hands = sorted(rates["hand"].unique())
    objects = sorted(rates["object"].unique())
    with style():
        fig = _figure(max(4.0, 0.6 * len(objects) * max(len(hands), 1) + 2.0), 3.4)
        ax = fig.subplots()
        w = 0.8 / max(len(hands), 1)
        for k, hand in enumerate(hands):
            sub = rates[rates["hand"] == hand].set_index("object").reindex(objects)
            x = np.arange(len(objects)) + (k - (len(hands) - 1) / 2) * w
            r = sub["success_rate"].to_numpy(dtype=float)
            lo, hi = sub["lower"].to_numpy(dtype=float), sub["upper"].to_numpy(dtype=float)
            ok = np.isfinite(r)
            ax.bar(x[ok], r[ok], w * 0.95, color=HAND_COLOURS[k % len(HAND_COLOURS)], label=hand,
                   yerr=np.vstack([r[ok] - lo[ok], hi[ok] - r[ok]]), error_kw=dict(lw=0.8, capsize=2))
            for xi, ri, n in zip(x[ok], r[ok], sub["voting"].to_numpy()[ok]):
                # inside the bar when it is tall enough to hold the label, else dark above the axis
                tall = ri > 0.15
                ax.text(xi if tall else xi + 0.3 * w, 0.02, f"n={int(n)}", ha="center", va="bottom", fontsize=6,
                        rotation=90, color="white" if tall else "0.25")
        ax.set_xticks(np.arange(len(objects)), objects, rotation=30, ha="right")
        ax.set_ylim(0, 1.15)
        ax.set_ylabel("success rate (stable / non-excluded)")
        ax.legend(frameon=False, ncol=max(len(hands), 1), loc="upper left")
        ax.set_title("Per-object success rates (95 % Wilson intervals)")
        if rates.empty:
            _note(ax, "no executions")
        return save_figure(fig, path)
