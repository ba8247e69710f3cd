"""End-to-end runs of the workflow on config/tiny.yaml, in a temporary working directory."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))


def snakemake(workdir: Path, *args: str, configfile: str | None = "config/tiny.yaml", check=True, env=None):
    """Run snakemake on the repo's Snakefile with ``workdir`` as working directory."""
    cmd = [SNAKEMAKE, "-s", str(REPO / "Snakefile"), "-d", str(workdir), "--cores", "2"]
    if configfile:
        cmd += ["--configfile", str(REPO / configfile)]  # an absolute path stays as it is
    cmd += list(args)
    run_env = dict(os.environ, MPLBACKEND="Agg", **(env or {}))
    run_env.pop("MLFLOW_TRACKING_URI", None)
    proc = subprocess.run(cmd, capture_output=True, text=True, env=run_env, cwd=workdir)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-6000:]}")
    return proc
