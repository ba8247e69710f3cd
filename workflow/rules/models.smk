# Models: the paper's Tables I and II and the experiments beyond them, every run tracked in MLflow.


localrules:
    init_mlflow,
    make_tables,


rule init_mlflow:
    output:
        "results/mlflow/experiment.json",
    params:
        uri=MLFLOW_URI,
        experiment=config["study"],
        artifacts="results/mlartifacts",
    log:
        "logs/init_mlflow/init_mlflow.log",
    script:
        "../scripts/init_mlflow.py"


rule select_models:
    input:
        dataset="results/datasets/{dataset}.parquet",
        store="results/mlflow/experiment.json",
    output:
        "results/models/{dataset}/{scheme}/{features}/results.parquet",
    params:
        specs=model_job_specs,
        hands=lambda wc: DATASETS[wc.dataset],
        objects=lambda wc: sorted({o for h in DATASETS[wc.dataset] for o in objects_of(h)}),
        uri=MLFLOW_URI,
        experiment=config["study"],
        config_digest=upstream_config_digest(),
        seed=config["seed"],
        cv_folds=config["models"]["cv_folds"],
        test_size=config["models"]["test_size"],
    log:
        "logs/select_models/{dataset}/{scheme}/{features}.log",
    threads: 1
    resources:
        mem_mb=RESOURCES["select_models"]["mem_mb"],
        runtime=RESOURCES["select_models"]["runtime"],
    benchmark:
        "results/benchmarks/select_models/{dataset}/{scheme}/{features}.tsv"
    script:
        "../scripts/select_models.py"


rule make_tables:
    input:
        model_results(),
    output:
        results="results/tables/model_results.parquet",
        table1=multiext("results/tables/table1", ".csv", ".md", ".tex"),
        table2=multiext("results/tables/table2", ".csv", ".md", ".tex"),
        summary=multiext("results/tables/summary", ".csv", ".md", ".tex"),
        # shown in the report's page as tables (the files above are its downloads)
        table1_html=report("results/tables/table1.html", caption="../report/table1_table.rst", category="Tables"),
        table2_html=report("results/tables/table2.html", caption="../report/table2_table.rst", category="Tables"),
        summary_html=report("results/tables/summary.html", caption="../report/summary_table.rst", category="Tables"),
        confusions=expand("results/tables/confusion_{which}.csv", which=CONFUSIONS),
    params:
        table1_dataset=config["models"]["table1_dataset"] or TABLE1_DATASET,
        table2_dataset=config["models"]["table2_dataset"] or TABLE2_DATASET,
    log:
        "logs/make_tables/make_tables.log",
    script:
        "../scripts/make_tables.py"
