"""Per-hand normalisation thresholds and the Spearman matrix of the raw metrics."""

from graspqm.logs import setup_logging
from graspqm.stages.metrics import run_fit_thresholds

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
run_fit_thresholds(
    list(snakemake.input.metrics),  # noqa: F821
    snakemake.wildcards.hand,  # noqa: F821
    snakemake.output.thresholds,  # noqa: F821
    snakemake.output.correlation,  # noqa: F821
    params=snakemake.params.thresholds,  # noqa: F821
    log=log,
)
