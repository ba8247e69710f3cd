"""Normalisation thresholds of the quality metrics, and their correlation.

Per hand, over every candidate of that hand: ``lower`` and ``upper`` are the 1st and
99th percentiles of each raw metric (configurable; min/max allowed), and a metric is
normalised as ``clip((x - lower) / (upper - lower), 0, 1)``. docs/metrics.md;
the rule is ours (the paper's earlier study does not give its own).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from .errors import InputError
from .metrics import SEVEN

METHODS = ("percentile", "minmax")
THRESHOLD_COLUMNS = ["hand", "metric", "lower", "upper", "method", "n"]


def _check_columns(df: pd.DataFrame, columns: Sequence[str], what: str) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise InputError(None, f"missing columns {missing}; has {list(df.columns)}", key=what)


def fit_thresholds(
    metrics_df: pd.DataFrame,
    hand: str,
    method: str = "percentile",
    lower: float = 1.0,
    upper: float = 99.0,
    columns: Sequence[str] = SEVEN,
) -> pd.DataFrame:
    """Lower and upper thresholds of each metric over one hand's candidates.

    Parameters
    ----------
    metrics_df : DataFrame
        Raw metrics, one row per candidate grasp of ``hand`` (all its objects).
    hand : str
        Name written to the ``hand`` column.
    method : {"percentile", "minmax"}
        ``percentile``: ``lower`` / ``upper`` are percentiles in [0, 100] (linear
        interpolation, numpy's default); ``minmax``: the minimum and the maximum
        (``lower`` / ``upper`` are ignored).
    lower, upper : float
        Percentiles for ``method="percentile"``, ``0 <= lower < upper <= 100``.
    columns : sequence of str
        Metrics to fit; the paper's seven by default.

    Returns
    -------
    DataFrame with columns ``hand, metric, lower, upper, method, n``
        One row per metric. Non-finite values (NaN where an input was missing) are
        left out and ``n`` counts the finite ones; with ``n == 0`` both thresholds
        are NaN.
    """
    if method not in METHODS:
        raise InputError(None, f"unknown method {method!r}; expected one of {list(METHODS)}", key="method")
    if method == "percentile" and not (0.0 <= lower < upper <= 100.0):
        raise InputError(None, f"expected 0 <= lower < upper <= 100, got lower={lower}, upper={upper}",
                         key="lower/upper")
    columns = list(columns)
    _check_columns(metrics_df, columns, "metrics")
    rows = []
    for name in columns:
        x = metrics_df[name].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        if x.size == 0:
            lo = hi = np.nan
        elif method == "minmax":
            lo, hi = float(x.min()), float(x.max())
        else:
            lo, hi = (float(v) for v in np.percentile(x, [lower, upper]))
        rows.append({"hand": str(hand), "metric": name, "lower": lo, "upper": hi,
                     "method": method, "n": int(x.size)})
    out = pd.DataFrame(rows, columns=THRESHOLD_COLUMNS)
    out["n"] = out["n"].astype("int64")
    return out


def normalise(metrics_df: pd.DataFrame, thresholds_df: pd.DataFrame) -> pd.DataFrame:
    """Add ``<metric>_norm`` = clip((x - lower) / (upper - lower), 0, 1) for each metric.

    Parameters
    ----------
    metrics_df : DataFrame
        Raw metrics. When ``thresholds_df`` holds several hands, a ``hand`` column
        picks each row's thresholds; with one hand it applies to every row.
    thresholds_df : DataFrame
        As returned by ``fit_thresholds`` (possibly concatenated over hands).

    Returns
    -------
    DataFrame
        A copy of ``metrics_df`` with the ``*_norm`` columns appended. A constant
        metric (``upper == lower``) normalises to 0; NaN stays NaN.
    """
    _check_columns(thresholds_df, THRESHOLD_COLUMNS, "thresholds")
    hands = thresholds_df["hand"].unique()
    if len(hands) == 0:
        raise InputError(None, "no thresholds", key="thresholds")
    dup = thresholds_df.duplicated(["hand", "metric"])
    if dup.any():
        rows = thresholds_df.loc[dup, ["hand", "metric"]].values.tolist()
        raise InputError(None, f"duplicate (hand, metric) rows: {rows}", key="thresholds")
    if np.any(thresholds_df["upper"].to_numpy(float) < thresholds_df["lower"].to_numpy(float)):
        raise InputError(None, "a row has upper < lower", key="thresholds")
    if len(hands) > 1 or "hand" in metrics_df.columns:
        if "hand" not in metrics_df.columns:
            raise InputError(None, f"thresholds of several hands {list(hands)} need a 'hand' column", key="metrics")
        row_hand = metrics_df["hand"].astype(str).to_numpy()
        unknown = sorted(set(row_hand) - set(map(str, hands)))
        if unknown:
            raise InputError(None, f"no thresholds for hands {unknown}", key="hand")
    else:
        row_hand = np.full(len(metrics_df), str(hands[0]), dtype=object)

    out = metrics_df.copy()
    t = thresholds_df.assign(hand=thresholds_df["hand"].astype(str))
    hands_of_rows = pd.Series(row_hand)
    for name in t["metric"].unique():
        _check_columns(metrics_df, [name], "metrics")
        sub = t[t["metric"] == name].set_index("hand")
        lacking = sorted(set(row_hand) - set(sub.index))
        if lacking:
            raise InputError(None, f"no threshold of {name} for hands {lacking}", key="thresholds")
        lo = hands_of_rows.map(sub["lower"]).to_numpy(dtype=float)
        hi = hands_of_rows.map(sub["upper"]).to_numpy(dtype=float)
        x = metrics_df[name].to_numpy(dtype=float)
        span = hi - lo
        with np.errstate(invalid="ignore", divide="ignore"):
            z = np.where(span > 0, (x - lo) / np.where(span > 0, span, 1.0), 0.0)
        z = np.clip(z, 0.0, 1.0)
        out[f"{name}_norm"] = np.where(np.isfinite(x) & np.isfinite(lo) & np.isfinite(hi), z, np.nan)
    return out


def spearman_matrix(metrics_df: pd.DataFrame, columns: Sequence[str] = SEVEN) -> pd.DataFrame:
    """Spearman rank correlation of the metrics, square, metric names as index and columns.

    Pairwise over rows where both metrics are finite; NaN where a metric is constant
    (its rank correlation is undefined).
    """
    columns = list(columns)
    _check_columns(metrics_df, columns, "metrics")
    x = metrics_df[columns].astype(float).replace([np.inf, -np.inf], np.nan)
    corr = x.corr(method="spearman")
    corr.index.name = None
    corr.columns.name = None
    return corr.loc[columns, columns]


# --------------------------------------------------------------------------- the thresholds stage

#: Columns the thresholds stage normalises: the seven and the Ferrari-Canny epsilon.
NORMALISED = (*SEVEN, "epsilon")
