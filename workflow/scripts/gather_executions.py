"""Gather a hand x object's execution shards into results/{hand}/{object}/executions.parquet."""

from graspqm.logs import setup_logging
from graspqm.stages.simulate import run_gather

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
run_gather(
    list(snakemake.input.shards),  # noqa: F821
    snakemake.output[0],  # noqa: F821
    candidates_path=snakemake.input.candidates,  # noqa: F821
    log=log,
)
