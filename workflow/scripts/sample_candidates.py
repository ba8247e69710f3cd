"""Plan one hand x object's candidate grasps: results/{hand}/{object}/candidates.parquet and the rejection summary."""

from graspqm.stages.candidates import run_sample_candidates
from graspqm.logs import setup_logging
from graspqm.objects import ObjectFiles

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
run_sample_candidates(
    snakemake.input.sidecar,  # noqa: F821
    ObjectFiles(snakemake.input.properties, snakemake.input.mesh, snakemake.input.convex),  # noqa: F821
    snakemake.output.candidates,  # noqa: F821
    snakemake.output.summary,  # noqa: F821
    params=snakemake.params.candidates,  # noqa: F821
    seed=snakemake.params.seed,  # noqa: F821
    log=log,
)
