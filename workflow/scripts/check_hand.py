"""Check a hand (URDF + sidecar) and write its summary, results/hands/{hand}/hand.json."""

from graspqm.stages.hands import run_check_hand
from graspqm.logs import setup_logging

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
run_check_hand(snakemake.input.sidecar, snakemake.output.summary, log)  # noqa: F821
