"""Cluster labels: from executions to the per-execution dataset.

An execution is Stable or Unstable (the binary scale) or Excluded (a protocol
exception: it does not vote); which exceptions exclude is the *exclusion policy*
(``paper`` or ``outcome``, :func:`graspqm.simulation.protocol.policy_outcome`,
docs/simulation.md "Exclusion policies"). A *cluster* is every voting execution of one
candidate grasp (one ``grasp_id``: every stable pose, weight variant, pose-noise draw
and gravity tilt of it). The paper's 3-category scale labels every execution of a
cluster by the cluster's outcomes (docs/models.md):

- all stable -> ``robust``; all unstable -> ``futile``; mixed -> ``fragile``
  (for every execution of the cluster, the stable ones included).

Each row also carries its cluster's ``votes``, ``success_rate`` (stable share) and the
Wilson score interval ``ci_low``/``ci_high`` of it (95 %), so a stricter Robust
(e.g. ``ci_low >= 0.9``) can be picked. A cluster with fewer than ``min_votes`` votes
yields no rows (``short_clusters`` in the summary), and a cluster whose executions are
all excluded yields none either (``all_excluded_clusters``); both are counted, never
dropped silently.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from .errors import InputError
from .metrics import SEVEN
from .outcomes import EXCLUSION_POLICIES, OUTCOMES, policy_outcome
from .perturbations import Perturbations, enough_votes

#: Normalised feature columns of the paper's seven metrics.
SEVEN_NORM: tuple[str, ...] = tuple(f"{m}_norm" for m in SEVEN)
#: Extra features offered beyond the paper (never inside the seven).
EXTRA_FEATURES: tuple[str, ...] = ("epsilon_norm", "force_closure", "n_contacts", "family_power",
                                  "family_precision", "family_antipodal")

BINARY = ("stable", "unstable")
CATEGORIES = ("robust", "fragile", "futile")

ID_COLUMNS = ("grasp_id", "hand", "object", "trial", "stable_pose", "weight_variant")
#: Cluster columns every dataset row carries.
CLUSTER_COLUMNS = ("votes", "success_rate", "ci_low", "ci_high")


def wilson_interval(k, n, confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of the proportion k/n: (lower, upper); NaN where n = 0.

    ``lower = (p + z^2/2n - z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)``, z the
    two-sided normal quantile of ``confidence`` (8 of 8 at 95 %: 0.676 to 1).
    """
    # scipy.stats costs about a second to import, and this module is read by the workflow's parse
    from scipy.stats import norm

    k, n = np.asarray(k, dtype=float), np.asarray(n, dtype=float)
    z = float(norm.ppf(0.5 + confidence / 2.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        denom = 1.0 + z**2 / n
        centre = (p + z**2 / (2.0 * n)) / denom
        half = z * np.sqrt(p * (1.0 - p) / n + z**2 / (4.0 * n**2)) / denom
        # at k = 0 or k = n one bound is p itself, which rounding can put a hair past it
        return np.minimum(centre - half, p).clip(0.0, 1.0), np.maximum(centre + half, p).clip(0.0, 1.0)


def voting_outcome(executions: pd.DataFrame, policy: str = "paper", source: str = "executions",
                   rule: Perturbations | None = None) -> np.ndarray:
    """Each execution's outcome under the exclusion ``policy`` (stable / unstable / excluded).

    With ``rule`` (the study's perturbations), a policy counts a cluster's draws only up to
    the round where it had enough votes (:func:`graspqm.perturbations.enough_votes`); the
    later rounds, drawn for another policy, do not vote under it ("excluded"). The shard
    stops drawing at the headline policy's point, so for that policy nothing changes; for
    the other it keeps the vote set that policy's own rule would have drawn, which is what
    lets the shard stop running noisy trials on through a collision once the ``outcome``
    policy has its votes (docs/simulation.md, "Exclusion policies").
    """
    if policy not in EXCLUSION_POLICIES:
        raise InputError(source, f"unknown exclusion policy {policy!r}; known: {list(EXCLUSION_POLICIES)}",
                         key="simulation.exclusion_policy")
    if policy == "paper":
        vote = executions["outcome"].to_numpy(dtype=object)
    else:
        _require(executions, ("outcome", "failure_mode", "final_outcome", "nominal"), source)
        vote = policy_outcome(executions["outcome"], executions["failure_mode"].fillna(""),
                              executions["final_outcome"], executions["nominal"], policy)
    if rule is not None and len(executions):
        vote = np.where(_counted(executions, vote, rule, source), vote, "excluded")
    return vote


def _counted(executions: pd.DataFrame, vote, rule: Perturbations | None, source: str = "executions") -> np.ndarray:
    if rule is None or not len(executions):
        return np.ones(len(executions), dtype=bool)
    _require(executions, ("grasp_id", "noise_draw"), source)
    return counted_rounds(executions["grasp_id"], executions["noise_draw"], vote, rule)


def counting_rule(samples: int | None, min_votes: int = 1, settle_fragile: bool = False) -> Perturbations | None:
    """The ``rule`` of :func:`voting_outcome` from the study's draws (``None`` when ``samples`` is: every round counts)."""
    if samples is None:
        return None
    return Perturbations(samples=int(samples), min_votes=int(min_votes), settle_fragile=bool(settle_fragile))


def counted_rounds(grasp_id, noise_draw, vote, rule: Perturbations) -> np.ndarray:
    """Per execution: is its round (draw) among those its cluster's policy counts?

    Rounds in draw order, each cluster's votes summed round by round; a round counts when
    the cluster did not have enough (:func:`graspqm.perturbations.enough_votes`) after
    the rounds before it.
    """
    vote = np.asarray(vote, dtype=object)
    df = pd.DataFrame({"g": np.asarray(grasp_id), "k": np.asarray(noise_draw, dtype=np.int64),
                       "v": vote != "excluded", "s": vote == "stable"})
    per = df.groupby(["g", "k"], sort=True)[["v", "s"]].sum()
    cum = per.groupby(level="g").cumsum()
    k = per.index.get_level_values("k").to_numpy()
    done = enough_votes(rule, k + 1, cum["v"].to_numpy(), cum["s"].to_numpy(), (cum["v"] - cum["s"]).to_numpy())
    done = pd.Series(done, index=per.index)
    # a round counts while no earlier round had already made the cluster's votes enough
    before = done.groupby(level="g").shift(1, fill_value=False).astype(bool).groupby(level="g").cummax()
    keep = ~before
    return keep.reindex(pd.MultiIndex.from_arrays([df["g"], df["k"]])).to_numpy(dtype=bool)


def cluster_votes(executions: pd.DataFrame, policy: str = "paper", rule: Perturbations | None = None) -> pd.DataFrame:
    """Per grasp_id (with hand, object): ``votes`` and ``stable`` under ``policy`` (``rule``: :func:`voting_outcome`)."""
    vote = voting_outcome(executions, policy, rule=rule)
    df = pd.DataFrame({"grasp_id": executions["grasp_id"].to_numpy(), "hand": executions["hand"].to_numpy(),
                       "object": executions["object"].to_numpy(),
                       "voting": vote != "excluded", "stable": vote == "stable"})
    return df.groupby(["grasp_id", "hand", "object"], sort=False)[["voting", "stable"]].sum().rename(
        columns={"voting": "votes"}).reset_index()


def _require(df: pd.DataFrame, columns: Sequence[str], what: str) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise InputError(what, f"missing column(s) {missing}; have {list(df.columns)}", key="columns")


def label_clusters(executions: pd.DataFrame, source: str = "executions", policy: str = "paper",
                   min_votes: int = 1, settle_fragile: bool = False,
                   rule: Perturbations | None = None) -> pd.DataFrame:
    """Label every voting execution with its binary outcome and its cluster's category.

    Parameters
    ----------
    executions : DataFrame
        One row per execution with at least ``grasp_id, hand, object, trial,
        stable_pose, weight_variant, outcome`` (``outcome`` in stable/unstable/excluded).
    source : str
        Name of the table for error messages (a file path, say).
    policy : str
        Exclusion policy, ``paper`` (the recorded ``outcome``) or ``outcome`` (needs
        ``failure_mode``, ``final_outcome``, ``nominal``).
    min_votes : int
        Clusters with fewer voting executions yield no rows (count them with
        :func:`cluster_votes`).
    settle_fragile : bool
        A Fragile cluster is kept below ``min_votes`` (the simulation stopped drawing
        once it was Fragile whatever followed: ``perturbations.settle_fragile``).
    rule : Perturbations, optional
        The study's draws: each policy counts the rounds up to where it had enough
        votes (:func:`voting_outcome`); ``None`` counts every round.

    Returns
    -------
    DataFrame
        One row per voting execution of a cluster with at least ``min_votes`` votes, in
        input order: the id columns, ``gravity_tilt_deg`` (0 when the table has none),
        ``binary`` (stable/unstable), ``category`` (robust/fragile/futile),
        ``cluster_size`` and ``votes`` (voting executions of the grasp),
        ``success_rate`` and its 95 % Wilson interval ``ci_low``, ``ci_high``.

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
    vote = voting_outcome(executions, policy, source, rule)
    tilt = executions["gravity_tilt_deg"] if "gravity_tilt_deg" in executions.columns else 0.0
    kept = executions[list(ID_COLUMNS)].assign(gravity_tilt_deg=tilt, outcome=vote)
    kept = kept.loc[kept["outcome"] != "excluded"].copy()
    stable = (kept["outcome"] == "stable").astype(np.int64)
    g = stable.groupby(kept["grasp_id"])
    n_stable = g.transform("sum")
    size = g.transform("size")
    category = np.where(n_stable == size, "robust", np.where(n_stable == 0, "futile", "fragile"))
    out = kept[[*ID_COLUMNS, "gravity_tilt_deg"]].copy()
    out["gravity_tilt_deg"] = out["gravity_tilt_deg"].astype(np.float64)
    out["binary"] = kept["outcome"].to_numpy()
    out["category"] = category
    out["cluster_size"] = size.to_numpy()
    out["votes"] = size.to_numpy()
    out["success_rate"] = (n_stable / size).to_numpy(dtype=float)
    lo, hi = wilson_interval(n_stable.to_numpy(), size.to_numpy())
    out["ci_low"], out["ci_high"] = lo, hi
    keep = out["votes"] >= int(min_votes)
    if settle_fragile:
        keep |= out["category"] == "fragile"
    out = out[keep]
    return out.reset_index(drop=True)


def label_summary(executions: pd.DataFrame, labelled: pd.DataFrame | None = None, policy: str = "paper",
                  min_votes: int = 1, settle_fragile: bool = False,
                  rule: Perturbations | None = None) -> dict[str, pd.DataFrame]:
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
        executions per category, stable/unstable executions, excluded executions,
        ``uncounted_executions`` (in rounds the policy does not count, drawn for another
        one: neither votes nor exclusions; 0 without ``rule``), ``all_excluded_clusters`` (grasps without a vote) and ``short_clusters`` (grasps
        with 1 to ``min_votes`` - 1 votes, left out of the dataset), plus a ``TOTAL`` row
        per hand. ``"excluded"``: per (hand, object, failure_mode): excluded executions.
    """
    if labelled is None:
        labelled = label_clusters(executions, policy=policy, min_votes=min_votes, settle_fragile=settle_fragile,
                                  rule=rule)
    keys = ["hand", "object"]
    cand = executions.groupby(keys)["grasp_id"].nunique().rename("candidates")
    raw = voting_outcome(executions, policy)
    skip = ~_counted(executions, raw, rule)
    excl = executions[(raw == "excluded") & ~skip]
    n_excl = excl.groupby(keys).size().rename("excluded_executions")
    # rounds drawn for another policy: neither a vote nor an exclusion under this one
    n_skip = executions[skip].groupby(keys).size().rename("uncounted_executions")
    votes = cluster_votes(executions, policy, rule)
    all_excl = votes[votes["votes"] == 0].groupby(keys)["grasp_id"].nunique().rename("all_excluded_clusters")
    is_short = (votes["votes"] > 0) & (votes["votes"] < min_votes)
    if settle_fragile:
        is_short &= (votes["stable"] == 0) | (votes["stable"] == votes["votes"])
    short = votes[is_short].groupby(keys)["grasp_id"].nunique().rename("short_clusters")
    clusters = labelled.drop_duplicates("grasp_id")
    ccl = clusters.groupby(keys)["category"].value_counts().unstack(fill_value=0)
    ccl = ccl.reindex(columns=list(CATEGORIES), fill_value=0).add_suffix("_clusters")
    ecl = labelled.groupby(keys)["category"].value_counts().unstack(fill_value=0)
    ecl = ecl.reindex(columns=list(CATEGORIES), fill_value=0).add_suffix("_executions")
    bcl = labelled.groupby(keys)["binary"].value_counts().unstack(fill_value=0)
    bcl = bcl.reindex(columns=list(BINARY), fill_value=0).add_suffix("_executions")
    table = pd.concat([cand, ccl, ecl, bcl, n_excl, n_skip, all_excl, short], axis=1)
    table = table.reindex(columns=[*table.columns]).fillna(0).astype(np.int64)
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
    policy: str = "paper",
    min_votes: int = 1,
    settle_fragile: bool = False,
    rule: Perturbations | None = None,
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
    policy : str
        Exclusion policy (``paper`` or ``outcome``).
    min_votes : int
        Clusters with fewer votes are left out (counted as ``short_clusters``).
    settle_fragile : bool
        Fragile clusters are kept below ``min_votes`` (see :func:`label_clusters`).
    rule : Perturbations, optional
        The rounds each policy counts (see :func:`label_clusters`).

    Returns
    -------
    dataset : DataFrame
        One row per voting execution of a cluster with at least ``min_votes`` votes:
        ``grasp_id, hand, object, trial, stable_pose, weight_variant, gravity_tilt_deg``,
        the features, ``binary``, ``category``, ``votes``, ``success_rate``,
        ``ci_low``, ``ci_high``.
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
    labelled = label_clusters(executions, source=", ".join(sources) if len(sources) < 4 else "executions",
                              policy=policy, min_votes=min_votes, settle_fragile=settle_fragile, rule=rule)
    features = [*SEVEN_NORM, *EXTRA_FEATURES]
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
    for c in ("force_closure", "n_contacts", *(f for f in EXTRA_FEATURES if f.startswith("family_"))):
        dataset[c] = dataset[c].astype(np.float64)
    cols = [*ID_COLUMNS, "gravity_tilt_deg", *family, *features, "binary", "category", *CLUSTER_COLUMNS]
    dataset = dataset[cols]
    return dataset, label_summary(executions, labelled, policy=policy, min_votes=min_votes,
                                  settle_fragile=settle_fragile, rule=rule)
