"""Plan vs execution over the nominal executions, and each metric's AUC on the planned and the realised grasp."""

from graspqm.logs import setup_logging
from graspqm.stages.report import run_compare_plan_and_execution

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
out = snakemake.output  # noqa: F821
run_compare_plan_and_execution(
    snakemake.input.realised,  # noqa: F821
    snakemake.input.metrics,  # noqa: F821
    {k: out[k] for k in ("plan_csv", "plan_md", "auc_csv", "auc_md", "preshape_md", "families_csv", "families_md")},
    out.figure,
    log=log,
    datasets_paths=snakemake.input.datasets,  # noqa: F821
    candidates_paths=snakemake.input.candidates,  # noqa: F821
    summaries_paths=snakemake.input.summaries,  # noqa: F821
    hands_paths=snakemake.input.hands,  # noqa: F821
)
