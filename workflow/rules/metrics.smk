# Metrics: the seven quality metrics per candidate, per-hand thresholds, normalised metrics.


localrules:
    fit_thresholds,
    normalise_metrics,
    compute_realised_metrics,  # a few hundred grasps per pair: seconds


rule compute_metrics:
    input:
        candidates="results/{hand}/{object}/candidates.parquet",
        properties="results/objects/{object}/properties.json",
        mesh="results/objects/{object}/mesh.obj",
        convex="results/objects/{object}/convex_parts.obj",
        sidecar=hand_sidecar,
        hand_files=hand_files,  # the URDF and meshes load_hand reads beside the sidecar
        hand="results/hands/{hand}/hand.json",
    output:
        "results/{hand}/{object}/metrics.parquet",
    params:
        metrics=canonical(config["metrics"]),
    log:
        "logs/compute_metrics/{hand}/{object}.log",
    threads: 1
    resources:
        mem_mb=RESOURCES["compute_metrics"]["mem_mb"],
        runtime=RESOURCES["compute_metrics"]["runtime"],
    benchmark:
        "results/benchmarks/compute_metrics/{hand}/{object}.tsv"
    script:
        "../scripts/compute_metrics.py"


rule fit_thresholds:
    input:
        metrics=metrics_of_hand,
    output:
        thresholds="results/{hand}/thresholds.parquet",
        correlation="results/{hand}/metric_correlation.parquet",
    params:
        thresholds=canonical(config["thresholds"]),
    log:
        "logs/fit_thresholds/{hand}.log",
    script:
        "../scripts/fit_thresholds.py"


rule normalise_metrics:
    input:
        metrics="results/{hand}/{object}/metrics.parquet",
        thresholds="results/{hand}/thresholds.parquet",
    output:
        "results/{hand}/{object}/metrics_norm.parquet",
    log:
        "logs/normalise_metrics/{hand}/{object}.log",
    script:
        "../scripts/normalise_metrics.py"


rule compute_realised_metrics:
    input:
        executions="results/{hand}/{object}/executions.parquet",
        candidates="results/{hand}/{object}/candidates.parquet",
        properties="results/objects/{object}/properties.json",
        mesh="results/objects/{object}/mesh.obj",
        convex="results/objects/{object}/convex_parts.obj",
        sidecar=hand_sidecar,
        hand_files=hand_files,  # the URDF and meshes load_hand reads beside the sidecar
        hand="results/hands/{hand}/hand.json",
    output:
        "results/{hand}/{object}/metrics_realised.parquet",
    params:
        metrics=canonical(config["metrics"]),
    log:
        "logs/compute_realised_metrics/{hand}/{object}.log",
    benchmark:
        "results/benchmarks/compute_realised_metrics/{hand}/{object}.tsv"
    script:
        "../scripts/compute_realised_metrics.py"
