"""How far the labels move with the exclusion policy (docs/simulation.md, "Exclusion policies").

:func:`label_sensitivity` labels the same executions under every policy and reports,
per scope (each hand, and the Table II dataset): the clusters, the Robust / Fragile /
Futile shares, the median and smallest votes, the share of clusters with votes under at
least two gravity tilts (``two_tilts``), the clusters left out for fewer than ``min_votes``
votes, the share of clusters (labelled under both) whose category differs from the
headline policy's, and, for the Table II dataset, the test accuracy of the paper's two
classifiers (grouped split, binary and 3-category labels) trained on each policy's
labels. The table is ``results/tables/label_sensitivity.{csv,md}``.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from .labels import CATEGORIES, build_dataset, counting_rule
from .learning.experiments import DEFAULT_GRIDS, ExperimentSpec
from .learning.models import InsufficientData, run_experiment
from .tables import markdown_table

LOG = logging.getLogger(__name__)

#: (classifier, label scheme) pairs of Table II evaluated per policy.
TABLE2_RUNS = (("knn", "binary"), ("tree", "binary"), ("knn", "category3"), ("tree", "category3"))


def _shares(dataset: pd.DataFrame) -> dict:
    clusters = dataset.drop_duplicates("grasp_id")
    n = len(clusters)
    tilts = dataset.groupby("grasp_id")["gravity_tilt_deg"].nunique()
    out = {"clusters": n, "median_votes": float(clusters["votes"].median()) if n else float("nan"),
           "min_votes_seen": int(clusters["votes"].min()) if n else 0,
           "two_tilts": float((tilts >= 2).mean()) if n else float("nan")}
    for c in CATEGORIES:
        out[c] = float((clusters["category"] == c).mean()) if n else float("nan")
    return out


def _changed(a: pd.DataFrame, b: pd.DataFrame) -> float:
    ca = a.drop_duplicates("grasp_id").set_index("grasp_id")["category"]
    cb = b.drop_duplicates("grasp_id").set_index("grasp_id")["category"]
    both = ca.index.intersection(cb.index)
    return float((ca[both] != cb[both]).mean()) if len(both) else float("nan")


def _table2_accuracy(dataset: pd.DataFrame, name: str, seed: int, cv_folds: int, test_size: float,
                     grids: Mapping[str, Mapping] | None) -> dict:
    grids = {**DEFAULT_GRIDS, **(grids or {})}
    out = {}
    for clf, scheme in TABLE2_RUNS:
        spec = ExperimentSpec(table="table2", dataset=name, label_scheme=scheme, feature_set="seven", classifier=clf,
                              grid=grids[clf], split="grouped")
        try:
            out[f"test_{clf}_{scheme}"] = float(run_experiment(dataset, spec, seed, cv_folds, test_size).test_accuracy)
        except InsufficientData as e:
            LOG.warning("label sensitivity: %s", e)
            out[f"test_{clf}_{scheme}"] = float("nan")
    return out


def label_sensitivity(
    executions: Sequence[pd.DataFrame],
    metrics: Sequence[pd.DataFrame],
    *,
    headline: str = "paper",
    policies: Sequence[str] = ("paper", "outcome"),
    min_votes: int = 1,
    settle_fragile: bool = False,
    samples: int | None = None,
    table2_dataset: str = "combined",
    table2_hands: Sequence[str] | None = None,
    seed: int = 0,
    cv_folds: int = 5,
    test_size: float = 0.2,
    grids: Mapping[str, Mapping] | None = None,
    accuracies: bool = True,
) -> pd.DataFrame:
    """One row per (scope, policy): label shares, changes against ``headline``, Table II accuracies.

    Parameters
    ----------
    executions, metrics : sequences of DataFrame
        Every hand x object pair's executions and normalised metrics.
    headline : str
        The policy the study's tables use; ``changed`` is measured against it.
    samples : int, optional
        The planned draws per (pose, variant): with it each policy counts the rounds up to
        where it had enough votes (:func:`graspqm.labels.voting_outcome`); ``None``: every round.
    table2_dataset, table2_hands : the Table II dataset's name and hands (default: every hand).
    accuracies : bool
        Fit the Table II classifiers per policy (off: label shares only).
    """
    ex = pd.concat(list(executions), ignore_index=True)
    hands = sorted(ex["hand"].unique())
    table2_hands = list(table2_hands) if table2_hands is not None else hands
    rule = counting_rule(samples, min_votes, settle_fragile)
    datasets = {pol: build_dataset([ex], list(metrics), policy=pol, min_votes=min_votes,
                                   settle_fragile=settle_fragile, rule=rule) for pol in policies}
    rows = []
    scopes = [(h, [h]) for h in hands]
    if table2_dataset not in hands:
        scopes.append((table2_dataset, table2_hands))
    for scope, members in scopes:
        for pol in policies:
            ds, summary = datasets[pol]
            part = ds[ds["hand"].isin(members)]
            ref = datasets[headline][0]
            lab = summary["labels"]
            tot = lab[(lab["object"] == "TOTAL") & lab["hand"].isin(members)]
            row = {"scope": scope, "policy": pol, **_shares(part),
                   "short_clusters": int(tot["short_clusters"].sum()),
                   "excluded_executions": int(tot["excluded_executions"].sum()),
                   "uncounted_executions": int(tot["uncounted_executions"].sum()),
                   "changed_vs_headline": _changed(part, ref[ref["hand"].isin(members)])}
            if accuracies and scope == table2_dataset:
                row.update(_table2_accuracy(part, scope, seed, cv_folds, test_size, grids))
            rows.append(row)
    out = pd.DataFrame(rows)
    for clf, scheme in TABLE2_RUNS:
        if f"test_{clf}_{scheme}" not in out.columns:
            out[f"test_{clf}_{scheme}"] = np.nan
    return out


def sensitivity_markdown(table: pd.DataFrame, headline: str, note: str = "") -> str:
    """The table as Markdown, shares and accuracies to 3 decimals."""
    t = table.copy()
    for c in t.columns:
        if t[c].dtype.kind == "f":
            t[c] = t[c].round(3)
    head = (f"Labels under each exclusion policy (headline: `{headline}`); `changed_vs_headline`: share of the "
            "clusters labelled under both whose category differs from the headline's; `uncounted_executions`: "
            "executions in rounds the policy does not count (drawn for the headline after this policy had its "
            "votes); `test_*`: Table II test accuracy (grouped split) of the classifier trained and tested on that "
            "policy's labels.\n\n")
    return head + markdown_table(t) + ("\n\n" + note if note else "") + "\n"
