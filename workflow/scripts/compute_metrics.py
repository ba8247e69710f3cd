"""The seven quality metrics (and extras) of one hand x object's candidates."""

from graspqm.logs import setup_logging
from graspqm.stages.metrics import run_compute_metrics
from graspqm.objects import ObjectFiles

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
run_compute_metrics(
    snakemake.input.candidates,  # noqa: F821
    ObjectFiles(snakemake.input.properties, snakemake.input.mesh, snakemake.input.convex),  # noqa: F821
    snakemake.input.sidecar,  # noqa: F821
    snakemake.output[0],  # noqa: F821
    params=snakemake.params.metrics,  # noqa: F821
    log=log,
)
