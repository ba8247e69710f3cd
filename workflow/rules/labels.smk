# Labels: per dataset (a set of hands), every non-excluded execution with its cluster's category.


localrules:
    build_dataset,


rule build_dataset:
    input:
        executions=lambda wc: pairs_of_dataset(wc.dataset, "results/{hand}/{object}/executions.parquet"),
        metrics=lambda wc: pairs_of_dataset(wc.dataset, "results/{hand}/{object}/metrics_norm.parquet"),
    output:
        dataset="results/datasets/{dataset}.parquet",
        labels="results/datasets/{dataset}_labels.parquet",
        excluded="results/datasets/{dataset}_excluded.parquet",
    log:
        "logs/build_dataset/{dataset}.log",
    script:
        "../scripts/build_dataset.py"
