# Objects: scale, check, mass properties per weight variant, rho, stable poses, convex parts.


rule prepare_object:
    input:
        mesh=object_mesh,
    output:
        mesh="results/objects/{object}/mesh.obj",
        convex="results/objects/{object}/convex_parts.obj",
        properties="results/objects/{object}/properties.json",
    params:
        object=object_config,
        prep=canonical(config["object_prep"]),
    log:
        "logs/prepare_object/{object}.log",
    threads: 1
    resources:
        mem_mb=RESOURCES["prepare_object"]["mem_mb"],
        runtime=RESOURCES["prepare_object"]["runtime"],
    benchmark:
        "results/benchmarks/prepare_object/{object}.tsv"
    script:
        "../scripts/prepare_object.py"
