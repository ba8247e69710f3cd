# Report: figures, grasp renders, the run summary; `snakemake --report results/report.html` collects them.


localrules:
    plot_figures,
    compare_plan_and_execution,


rule plot_figures:
    input:
        datasets=expand("results/datasets/{hand}.parquet", hand=HANDS),
        correlations=expand("results/{hand}/metric_correlation.parquet", hand=HANDS),
        executions=all_pairs("results/{hand}/{object}/executions.parquet"),
        confusions=expand("results/tables/confusion_{which}.csv", which=CONFUSIONS),
        table1="results/tables/table1.csv",
        table2="results/tables/table2.csv",
        candidates_summaries=all_pairs("results/{hand}/{object}/candidates_summary.parquet"),
    output:
        distributions=report(FIGURES["distributions"], caption="../report/distributions.rst", category="Metrics"),
        correlation=report(FIGURES["correlation"], caption="../report/correlation.rst", category="Metrics"),
        label_counts=report(FIGURES["label_counts"], caption="../report/label_counts.rst", category="Labels"),
        failure_modes=report(FIGURES["failure_modes"], caption="../report/failure_modes.rst", category="Labels"),
        success_rates=report(FIGURES["success_rates"], caption="../report/success_rates.rst", category="Labels"),
        confusion=report(FIGURES["confusion"], caption="../report/confusion.rst", category="Models"),
        table1=report(FIGURES["table1"], caption="../report/table1.rst", category="Models"),
        table2=report(FIGURES["table2"], caption="../report/table2.rst", category="Models"),
        run_summary_csv="results/tables/run_summary.csv",
        run_summary_md="results/tables/run_summary.md",
        run_summary_html=report("results/tables/run_summary.html", caption="../report/run_summary.rst", category="Tables"),
    log:
        "logs/plot_figures/plot_figures.log",
    benchmark:
        "results/benchmarks/plot_figures/plot_figures.tsv"
    script:
        "../scripts/plot_figures.py"


rule render_grasps:
    input:
        sidecar=hand_sidecar,
        hand_files=hand_files,  # the URDF and meshes load_hand reads beside the sidecar
        candidates=lambda wc: expand("results/{hand}/{object}/candidates.parquet", hand=wc.hand, object=objects_of(wc.hand)),
        objects=hand_object_files("properties.json"),
        meshes=hand_object_files("mesh.obj"),
        convex=hand_object_files("convex_parts.obj"),
        datasets="results/datasets/{hand}.parquet",
    output:
        examples=directory("results/figures/grasps/{hand}"),
        sheet=report("results/figures/grasps_{hand}.png", caption="../report/grasps.rst", category="Candidates"),
        gif=report("results/figures/execution_{hand}.gif", caption="../report/execution.rst", category="Candidates"),
        frames=directory("results/figures/execution_{hand}"),
    params:
        n_per_category=config["report"]["n_per_category"],
        size=config["report"]["size"],
        seed=config["seed"],
        lift_height=config["simulation"]["protocol"]["lift_height"],
    log:
        "logs/render_grasps/{hand}.log",
    benchmark:
        "results/benchmarks/render_grasps/{hand}.tsv"
    threads: 1
    resources:
        mem_mb=RESOURCES["render_grasps"]["mem_mb"],
        runtime=RESOURCES["render_grasps"]["runtime"],
    script:
        "../scripts/render_grasps.py"


rule compare_plan_and_execution:
    input:
        realised=all_pairs("results/{hand}/{object}/metrics_realised.parquet"),
        metrics=all_pairs("results/{hand}/{object}/metrics.parquet"),
        datasets=expand("results/datasets/{hand}.parquet", hand=HANDS),
        candidates=all_pairs("results/{hand}/{object}/candidates.parquet"),
        summaries=all_pairs("results/{hand}/{object}/candidates_summary.parquet"),
        hands=expand("results/hands/{hand}/hand.json", hand=HANDS),
    output:
        plan_csv="results/tables/plan_vs_execution.csv",
        plan_md=report("results/tables/plan_vs_execution.md", caption="../report/plan_vs_execution.rst",
                       category="Plan and execution"),
        auc_csv="results/tables/metric_success_auc.csv",
        auc_md="results/tables/metric_success_auc.md",
        preshape_md="results/tables/preshape_labels.md",
        families_csv="results/tables/families.csv",
        families_md=report("results/tables/families.md", caption="../report/families.rst", category="Candidates"),
        figure=report("results/figures/metric_success_auc.png", caption="../report/metric_success_auc.rst",
                      category="Plan and execution"),
    log:
        "logs/compare_plan_and_execution/compare_plan_and_execution.log",
    script:
        "../scripts/compare_plan_and_execution.py"
