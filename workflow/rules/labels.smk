# Labels: per dataset (a set of hands), every non-excluded execution with its cluster's category.


localrules:
    build_dataset,
    label_sensitivity,  # a few small kNN/tree fits per policy: a minute at most


rule build_dataset:
    input:
        executions=lambda wc: pairs_of_dataset(wc.dataset, "results/{hand}/{object}/executions.parquet"),
        metrics=lambda wc: pairs_of_dataset(wc.dataset, "results/{hand}/{object}/metrics_norm.parquet"),
    output:
        dataset="results/datasets/{dataset}.parquet",
        labels="results/datasets/{dataset}_labels.parquet",
        excluded="results/datasets/{dataset}_excluded.parquet",
    params:
        policy=config["simulation"]["exclusion_policy"],
        min_votes=config["simulation"]["perturbations"]["min_votes"],
        settle_fragile=config["simulation"]["perturbations"]["settle_fragile"],
        samples=config["simulation"]["perturbations"]["pose_noise"]["samples"],  # the rounds each policy counts
    log:
        "logs/build_dataset/{dataset}.log",
    script:
        "../scripts/build_dataset.py"


rule label_sensitivity:
    input:
        executions=all_pairs("results/{hand}/{object}/executions.parquet"),
        metrics=all_pairs("results/{hand}/{object}/metrics_norm.parquet"),
    output:
        csv="results/tables/label_sensitivity.csv",
        md="results/tables/label_sensitivity.md",
        html=report("results/tables/label_sensitivity.html", caption="../report/label_sensitivity.rst", category="Tables"),
    params:
        headline=config["simulation"]["exclusion_policy"],
        min_votes=config["simulation"]["perturbations"]["min_votes"],
        settle_fragile=config["simulation"]["perturbations"]["settle_fragile"],
        samples=config["simulation"]["perturbations"]["pose_noise"]["samples"],  # the rounds each policy counts
        seed=config["seed"],
        cv_folds=config["models"]["cv_folds"],
        test_size=config["models"]["test_size"],
        table2_dataset=config["models"]["table2_dataset"] or TABLE2_DATASET,
        table2_hands=DATASETS[config["models"]["table2_dataset"] or TABLE2_DATASET],
        grids=canonical(config["models"]["grids"]),
    log:
        "logs/label_sensitivity/label_sensitivity.log",
    benchmark:
        "results/benchmarks/label_sensitivity/label_sensitivity.tsv"
    script:
        "../scripts/label_sensitivity.py"
