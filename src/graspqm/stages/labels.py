"""The labels stages (``workflow/rules/labels.smk``): the labelled datasets and the labels' sensitivity
to the exclusion policy."""

from __future__ import annotations

import logging

from ..io import read_parquet, write_parquet, write_text
from ..labels import build_dataset, counting_rule
from ..sensitivity import label_sensitivity, sensitivity_markdown
from ..tables import to_html_page

LOG = logging.getLogger(__name__)


def run_build_dataset(executions_paths, metrics_paths, out_dataset, out_labels, out_excluded, *, log=None,
                      policy: str = "paper", min_votes: int = 1, settle_fragile: bool = False,
                      samples: int | None = None):
    """Workflow entry: ``results/datasets/{dataset}.parquet`` and its two summary tables.

    ``samples`` (the planned draws): each policy counts the rounds up to where it had enough votes
    (:func:`graspqm.labels.voting_outcome`); ``None`` counts every round."""
    log = log or logging.getLogger(__name__)
    executions = [read_parquet(p) for p in executions_paths]
    metrics = [read_parquet(p) for p in metrics_paths]
    rule = counting_rule(samples, min_votes, settle_fragile)
    dataset, summary = build_dataset(executions, metrics, sources=[str(p) for p in executions_paths],
                                     policy=policy, min_votes=min_votes, settle_fragile=settle_fragile, rule=rule)
    n_exec = sum(len(e) for e in executions)
    log.info("policy %s: %d executions -> %d dataset rows (%d excluded or in short clusters)", policy, n_exec,
             len(dataset), n_exec - len(dataset))
    labels = summary["labels"]
    totals = labels[labels["object"] == "TOTAL"]
    for row in totals.itertuples(index=False):
        log.info("%s: %d of %d clusters left out with fewer than min_votes %d votes (short_clusters), %d without a "
                 "vote", row.hand, row.short_clusters, row.candidates, min_votes, row.all_excluded_clusters)
    if len(dataset):
        per = dataset.drop_duplicates("grasp_id").groupby("hand")["votes"].median()
        log.info("median votes per cluster: %s", per.to_dict())
    log.info("labels per hand and object:\n%s", summary["labels"].to_string(index=False))
    log.info("excluded by failure mode:\n%s", summary["excluded"].to_string(index=False))
    write_parquet(dataset, out_dataset)
    write_parquet(summary["labels"], out_labels)
    write_parquet(summary["excluded"], out_excluded)
    return dataset, summary


def run_label_sensitivity(executions_paths, metrics_paths, out_csv, out_md, out_html=None, *, headline, min_votes,
                          seed, settle_fragile=False, samples=None,
                          cv_folds, test_size, table2_dataset, table2_hands, grids=None, log=None):
    """Workflow entry: ``results/tables/label_sensitivity.{csv,md}``."""
    log = log or LOG
    table = label_sensitivity([read_parquet(p) for p in executions_paths], [read_parquet(p) for p in metrics_paths],
                              headline=headline, min_votes=min_votes, settle_fragile=settle_fragile, samples=samples,
                              table2_dataset=table2_dataset,
                              table2_hands=table2_hands, seed=seed, cv_folds=cv_folds, test_size=test_size,
                              grids=grids)
    log.info("label sensitivity:\n%s", table.to_string(index=False))
    write_text(table.to_csv(index=False), out_csv)
    write_text(sensitivity_markdown(table, headline), out_md)
    if out_html is not None:
        write_text(to_html_page([("", table.round(3))], f"Labels under each exclusion policy (headline: "
                                f"{headline})"), out_html)
    return table
