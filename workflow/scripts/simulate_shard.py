"""Execute one shard of a hand x object's candidates in pybullet (results/{hand}/{object}/executions/{k}-of-{n}.parquet)."""

from graspqm.logs import setup_logging
from graspqm.objects import ObjectFiles
from graspqm.stages.simulate import run_simulate_shard

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
run_simulate_shard(
    snakemake.input.candidates,  # noqa: F821
    ObjectFiles(snakemake.input.properties, snakemake.input.mesh, snakemake.input.convex),  # noqa: F821
    snakemake.input.sidecar,  # noqa: F821
    snakemake.output[0],  # noqa: F821
    variants=snakemake.params.variants,  # noqa: F821
    shard=int(snakemake.wildcards.shard),  # noqa: F821
    n_shards=int(snakemake.wildcards.n),  # noqa: F821
    protocol=snakemake.params.protocol,  # noqa: F821
    perturbations=snakemake.params.perturbations,  # noqa: F821
    seed=snakemake.params.seed,  # noqa: F821
    exclusion_policy=snakemake.params.exclusion_policy,  # noqa: F821
    log=log,
)
