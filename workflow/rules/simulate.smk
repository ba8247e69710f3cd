# Simulation: every candidate executed in pybullet under perturbations, in shards; shards gathered.


localrules:
    gather_executions,


rule simulate_shard:
    input:
        candidates="results/{hand}/{object}/candidates.parquet",
        properties="results/objects/{object}/properties.json",
        mesh="results/objects/{object}/mesh.obj",
        convex="results/objects/{object}/convex_parts.obj",
        sidecar=hand_sidecar,
        hand_files=hand_files,  # the URDF and meshes load_hand reads beside the sidecar
        hand="results/hands/{hand}/hand.json",
    output:
        "results/{hand}/{object}/executions/{shard}-of-{n}.parquet",
    params:
        protocol=canonical(config["simulation"]["protocol"]),
        perturbations=canonical(config["simulation"]["perturbations"]),
        variants=weight_variants,
        seed=config["seed"],
        exclusion_policy=config["simulation"]["exclusion_policy"],
    log:
        "logs/simulate_shard/{hand}/{object}/{shard}-of-{n}.log",
    threads: 1
    resources:
        mem_mb=RESOURCES["simulate_shard"]["mem_mb"],
        runtime=shard_runtime,
    benchmark:
        "results/benchmarks/simulate_shard/{hand}/{object}/{shard}-of-{n}.tsv"
    script:
        "../scripts/simulate_shard.py"


rule gather_executions:
    input:
        shards=shards_of,
        candidates="results/{hand}/{object}/candidates.parquet",
    output:
        "results/{hand}/{object}/executions.parquet",
    log:
        "logs/gather_executions/{hand}/{object}.log",
    script:
        "../scripts/gather_executions.py"
