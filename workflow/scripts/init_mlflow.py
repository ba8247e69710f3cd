"""Create the MLflow store and the study's experiment once, before any model job logs to it."""

from graspqm.logs import setup_logging
from graspqm.stages.models import run_init_mlflow

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
p = snakemake.params  # noqa: F821
run_init_mlflow(p.uri, p.experiment, p.artifacts, snakemake.output[0], log=log)  # noqa: F821
