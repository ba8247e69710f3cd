# Candidates: sample approach poses and preshapes, close the hand kinematically, extract contacts.


rule sample_candidates:
    input:
        sidecar=hand_sidecar,
        hand_files=hand_files,  # the URDF and meshes load_hand reads beside the sidecar
        hand="results/hands/{hand}/hand.json",
        properties="results/objects/{object}/properties.json",
        mesh="results/objects/{object}/mesh.obj",
        convex="results/objects/{object}/convex_parts.obj",
    output:
        candidates="results/{hand}/{object}/candidates.parquet",
        summary="results/{hand}/{object}/candidates_summary.parquet",
    params:
        candidates=candidate_params,
        seed=config["seed"],
    log:
        "logs/sample_candidates/{hand}/{object}.log",
    threads: 1
    resources:
        mem_mb=RESOURCES["sample_candidates"]["mem_mb"],
        runtime=RESOURCES["sample_candidates"]["runtime"],
    benchmark:
        "results/benchmarks/sample_candidates/{hand}/{object}.tsv"
    script:
        "../scripts/sample_candidates.py"
