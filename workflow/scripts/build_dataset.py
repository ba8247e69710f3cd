"""One labelled dataset: every non-excluded execution of its hands, with cluster labels and features."""

from graspqm.stages.labels import run_build_dataset
from graspqm.logs import setup_logging

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
run_build_dataset(
    list(snakemake.input.executions),  # noqa: F821
    list(snakemake.input.metrics),  # noqa: F821
    snakemake.output.dataset,  # noqa: F821
    snakemake.output.labels,  # noqa: F821
    snakemake.output.excluded,  # noqa: F821
    log=log,
    policy=snakemake.params.policy,  # noqa: F821
    min_votes=snakemake.params.min_votes,  # noqa: F821
    settle_fragile=snakemake.params.settle_fragile,  # noqa: F821
    samples=snakemake.params.samples,  # noqa: F821
)
