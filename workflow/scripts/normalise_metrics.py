"""Normalised metrics (*_norm columns) of one hand x object with the hand's thresholds."""

from graspqm.logs import setup_logging
from graspqm.stages.metrics import run_normalise

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
run_normalise(snakemake.input.metrics, snakemake.input.thresholds, snakemake.output[0], log=log)  # noqa: F821
