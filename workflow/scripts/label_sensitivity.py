"""Labels and Table II accuracies under each exclusion policy (results/tables/label_sensitivity.{csv,md})."""

from graspqm.logs import setup_logging
from graspqm.stages.labels import run_label_sensitivity

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
p = snakemake.params  # noqa: F821
run_label_sensitivity(
    list(snakemake.input.executions),  # noqa: F821
    list(snakemake.input.metrics),  # noqa: F821
    snakemake.output.csv,  # noqa: F821
    snakemake.output.md,  # noqa: F821
    snakemake.output.html,  # noqa: F821
    headline=p.headline, min_votes=p.min_votes, settle_fragile=p.settle_fragile, samples=p.samples, seed=p.seed, cv_folds=p.cv_folds, test_size=p.test_size,
    table2_dataset=p.table2_dataset, table2_hands=list(p.table2_hands), grids=dict(p.grids), log=log,
)
