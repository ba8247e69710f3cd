"""Cluster labels: from executions to the per-execution dataset.

An execution is Stable or Unstable (the binary scale) or Excluded (a protocol
exception: it does not vote). A *cluster* is every non-excluded execution of one
candidate grasp (one ``grasp_id``). The paper's 3-category scale labels every
execution of a cluster by the cluster's outcomes (docs/models.md):

- all stable -> ``robust``; all unstable -> ``futile``; mixed -> ``fragile``
  (for every execution of the cluster, the stable ones included).

A cluster whose executions are all excluded yields no rows; it is counted in the
summary, never dropped silently.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from .errors import InputError
from .io import read_parquet
from .metrics import SEVEN

#: Normalised feature columns of the paper's seven metrics.
SEVEN_NORM: tuple[str, ...] = tuple(f"{m}_norm" for m in SEVEN)
#: Extra features offered beyond the paper (never inside the seven).
EXTRAS: tuple[str, ...] = ("epsilon_norm", "force_closure", "n_contacts", "family_power", "family_precision",
                          "family_antipodal")

OUTCOMES = ("stable", "unstable", "excluded")
BINARY = ("stable", "unstable")
CATEGORIES = ("robust", "fragile", "futile")

ID_COLUMNS = ("grasp_id", "hand", "object", "trial", "stable_pose", "weight_variant")
EXECUTION_COLUMNS = (*ID_COLUMNS, "outcome", "failure_mode")


def _require(df: pd.DataFrame, columns: Sequence[str], what: str) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise InputError(what, f"missing column(s) {missing}; have {list(df.columns)}", key="columns")


def label_clusters(executions: pd.DataFrame, source: str = "executions") -> pd.DataFrame:
    """Label every non-excluded execution with its binary outcome and its cluster's category.

    Parameters
    ----------
    executions : DataFrame
        One row per execution with at least ``grasp_id, hand, object, trial,
        stable_pose, weight_variant, outcome`` (``outcome`` in stable/unstable/excluded).
    source : str
        Name of the table for error messages (a file path, say).

    Returns
    -------
    DataFrame
        One row per non-excluded execution, in input order: the id columns,
        ``binary`` (stable/unstable), ``category`` (robust/fragile/futile) and
        ``cluster_size`` (non-excluded executions of the grasp).

    Raises
    ------
    InputError
        On a missing column or an outcome outside {stable, unstable, excluded}.
    """
    _require(executions, (*ID_COLUMNS, "outcome"), source)
    bad = ~executions["outcome"].isin(OUTCOMES)
    if bad.any():
        values = sorted(map(str, executions.loc[bad, "outcome"].unique()))
        raise InputError(source, f"outcome must be one of {list(OUTCOMES)}, got {values}", key="outcome")
    kept = executions.loc[executions["outcome"] != "excluded", list(ID_COLUMNS) + ["outcome"]].copy()
    stable = (kept["outcome"] == "stable").astype(np.int64)
    g = stable.groupby(kept["grasp_id"])
    n_stable = g.transform("sum")
    size = g.transform("size")
    category = np.where(n_stable == size, "robust", np.where(n_stable == 0, "futile", "fragile"))
    out = kept[list(ID_COLUMNS)].copy()
    out["binary"] = kept["outcome"].to_numpy()
    out["category"] = category
    out["cluster_size"] = size.to_numpy()
    return out.reset_index(drop=True)


def label_summary(executions: pd.DataFrame, labelled: pd.DataFrame | None = None) -> dict[str, pd.DataFrame]:
    """Count labels per hand and object, and excluded executions by failure mode.

    Parameters
    ----------
    executions : DataFrame
        The executions table (one or several hands), as given to :func:`label_clusters`.
    labelled : DataFrame, optional
        Its output; computed when not given.

    Returns
    -------
    dict of DataFrame
        ``"labels"``: per (hand, object): candidates, clusters per category,
        executions per category, stable/unstable executions, excluded executions and
        ``all_excluded_clusters`` (grasps that yield no rows), plus a ``TOTAL`` row
        per hand. ``"excluded"``: per (hand, object, failure_mode): excluded executions.
    """
    if labelled is None:
        labelled = label_clusters(executions)
    keys = ["hand", "object"]
    cand = executions.groupby(keys)["grasp_id"].nunique().rename("candidates")
    excl = executions[executions["outcome"] == "excluded"]
    n_excl = excl.groupby(keys).size().rename("excluded_executions")
    voting = set(labelled["grasp_id"])
    all_excl = (
        executions.loc[~executions["grasp_id"].isin(voting)].groupby(keys)["grasp_id"].nunique()
        .rename("all_excluded_clusters")
    )
    clusters = labelled.drop_duplicates("grasp_id")
    ccl = clusters.groupby(keys)["category"].value_counts().unstack(fill_value=0)
    ccl = ccl.reindex(columns=list(CATEGORIES), fill_value=0).add_suffix("_clusters")
    ecl = labelled.groupby(keys)["category"].value_counts().unstack(fill_value=0)
    ecl = ecl.reindex(columns=list(CATEGORIES), fill_value=0).add_suffix("_executions")
    bcl = labelled.groupby(keys)["binary"].value_counts().unstack(fill_value=0)
    bcl = bcl.reindex(columns=list(BINARY), fill_value=0).add_suffix("_executions")
    table = pd.concat([cand, ccl, ecl, bcl, n_excl, all_excl], axis=1).fillna(0).astype(np.int64)
    table = table.reset_index()
    totals = table.groupby("hand", as_index=False).sum(numeric_only=True)
    totals.insert(1, "object", "TOTAL")
    table = pd.concat([table, totals], ignore_index=True)
    # Each hand's TOTAL row after its objects.
    order = table.assign(_total=table["object"] == "TOTAL").sort_values(["hand", "_total", "object"]).index
    table = table.loc[order]
    modes = (
        excl.assign(failure_mode=excl["failure_mode"].fillna("").replace("", "unspecified"))
        .groupby([*keys, "failure_mode"]).size().rename("executions").reset_index()
        if "failure_mode" in excl.columns
        else pd.DataFrame(columns=[*keys, "failure_mode", "executions"])
    )
    return {"labels": table.reset_index(drop=True), "excluded": modes}


def build_dataset(
    executions_list: Sequence[pd.DataFrame],
    metrics_list: Sequence[pd.DataFrame],
    sources: Sequence[str] | None = None,
) -> tuple[pd.DataFrame, dict[str, pd.DataFrame]]:
    """Join labelled executions with the normalised metrics of their candidates.

    Parameters
    ----------
    executions_list : sequence of DataFrame
        Executions tables (one per hand x object, any number of hands).
    metrics_list : sequence of DataFrame
        Normalised metrics tables with ``grasp_id``, the ``Q_*_norm`` columns and
        the extras ``epsilon_norm, force_closure, n_contacts`` and ``family_*``.
    sources : sequence of str, optional
        Names (paths) of the executions tables, for error messages.

    Returns
    -------
    dataset : DataFrame
        One row per non-excluded execution: ``grasp_id, hand, object, trial,
        stable_pose, weight_variant``, the features, ``binary``, ``category``.
    summary : dict of DataFrame
        As :func:`label_summary`.

    Raises
    ------
    InputError
        When a ``grasp_id`` repeats across metrics tables or an executed
        ``grasp_id`` has no metrics (a bug upstream: nothing is dropped silently).
    """
    if not executions_list:
        raise InputError(None, "no executions tables given", key="executions")
    sources = list(sources) if sources is not None else [f"executions[{i}]" for i in range(len(executions_list))]
    for e, s in zip(executions_list, sources):
        _require(e, (*ID_COLUMNS, "outcome"), s)
    # Label the union: a cluster is all executions of a grasp_id, wherever they sit.
    executions = pd.concat(executions_list, ignore_index=True)
    labelled = label_clusters(executions, source=", ".join(sources) if len(sources) < 4 else "executions")
    features = [*SEVEN_NORM, *EXTRAS]
    metrics = pd.concat(metrics_list, ignore_index=True) if metrics_list else pd.DataFrame()
    _require(metrics, ["grasp_id", *features], "metrics")
    dup = metrics["grasp_id"].duplicated()
    if dup.any():
        raise InputError("metrics", f"grasp_id repeated: {metrics.loc[dup, 'grasp_id'].head(5).tolist()}", key="grasp_id")
    missing = ~labelled["grasp_id"].isin(metrics["grasp_id"])
    if missing.any():
        ids = labelled.loc[missing, "grasp_id"].unique()
        raise InputError(
            "metrics", f"{len(ids)} executed grasp(s) have no metrics, e.g. {ids[:5].tolist()}", key="grasp_id"
        )
    family = ["family"] if "family" in metrics else []  # the grasp family's name, for the report
    dataset = labelled.merge(metrics[["grasp_id", *family, *features]], on="grasp_id", how="left",
                             validate="many_to_one")
    for c in ("force_closure", "n_contacts", *(f for f in EXTRAS if f.startswith("family_"))):
        dataset[c] = dataset[c].astype(np.float64)
    cols = [*ID_COLUMNS, *family, *features, "binary", "category"]
    dataset = dataset[cols]
    return dataset, label_summary(executions, labelled)


def run_build_dataset(executions_paths, metrics_paths, out_dataset, out_labels, out_excluded, *, log=None):
    """Workflow entry: ``results/datasets/{dataset}.parquet`` and its two summary tables."""
    import logging

    from .io import write_parquet

    log = log or logging.getLogger(__name__)
    executions = [read_parquet(p) for p in executions_paths]
    metrics = [read_parquet(p) for p in metrics_paths]
    dataset, summary = build_dataset(executions, metrics, sources=[str(p) for p in executions_paths])
    n_exec = sum(len(e) for e in executions)
    log.info("%d executions -> %d dataset rows (%d excluded)", n_exec, len(dataset), n_exec - len(dataset))
    log.info("labels per hand and object:\n%s", summary["labels"].to_string(index=False))
    log.info("excluded by failure mode:\n%s", summary["excluded"].to_string(index=False))
    write_parquet(dataset, out_dataset)
    write_parquet(summary["labels"], out_labels)
    write_parquet(summary["excluded"], out_excluded)
    return dataset, summary
