"""Tables I and II (ours beside the paper's) and the beyond-the-paper summary."""

from pathlib import Path

from graspqm.logs import setup_logging
from graspqm.stages.models import run_make_tables

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
run_make_tables(
    list(snakemake.input),  # noqa: F821
    Path(snakemake.output.results).parent,  # noqa: F821
    table1_dataset=snakemake.params.table1_dataset,  # noqa: F821
    table2_dataset=snakemake.params.table2_dataset,  # noqa: F821
    log=log,
)
