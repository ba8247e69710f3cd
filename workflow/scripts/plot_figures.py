"""Make the report's figures (results/figures/) and the run summary (results/tables/run_summary.{csv,md}).

Named inputs (lists of paths): datasets, correlations, executions, confusions, table1, table2,
candidates_summaries. Named outputs: any keys of graspqm.stages.report.FIGURES; each output needs only
the inputs listed there.
"""

from graspqm.logs import setup_logging
from graspqm.stages.report import run_plot_figures

setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
run_plot_figures(dict(snakemake.input.items()), dict(snakemake.output.items()))  # noqa: F821
