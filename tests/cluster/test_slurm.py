"""The tiny study on a real single-node SLURM (tests/cluster/slurm_local.sh) equals a local run."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from .compare_runs import differences

pytestmark = pytest.mark.cluster

HERE = Path(__file__).resolve().parent
BOOKKEEPING = {"check_hand", "fit_thresholds", "normalise_metrics", "gather_executions", "build_dataset",
               "init_mlflow", "make_tables", "plot_figures", "compute_realised_metrics", "compare_plan_and_execution"}
HEAVY = {"prepare_object", "sample_candidates", "compute_metrics", "simulate_shard", "select_models",
         "render_grasps"}


def test_tiny_study_on_a_local_slurm_equals_a_local_run(tiny_run, tmp_path):
    script = HERE / "slurm_local.sh"
    env_python = {"PYTHON": sys.executable, "SNAKEMAKE": str(Path(sys.executable).with_name("snakemake"))}
    proc = subprocess.Popen(["bash", str(script), str(tmp_path), str(tiny_run[0])], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, **env_python})
    try:
        out, err = proc.communicate(timeout=2400)
    except subprocess.TimeoutExpired:
        proc.terminate()  # the script cancels its jobs and stops its daemons on SIGTERM
        out, err = proc.communicate(timeout=300)
        pytest.fail(f"{script} ran over 40 minutes:\n{out[-5000:]}\n{err[-5000:]}")
    if proc.returncode == 77:
        reason = next((line for line in err.splitlines() if line.startswith("SKIP:")), err.strip())
        pytest.skip(reason)
    assert proc.returncode == 0, f"{script} failed ({proc.returncode}):\n{out[-5000:]}\n{err[-5000:]}"

    # the script compared the runs; so does the test, from the files
    compared, problems = differences(tiny_run[0], tmp_path / "slurm")
    assert not problems, problems
    assert any("datasets/combined.parquet" in c for c in compared)
    assert any("executions.parquet" in c for c in compared)

    # only the heavy rules went to SLURM, each through sbatch; the bookkeeping ran in Snakemake's process
    log = (tmp_path / "slurm.log").read_text()
    remote = set(re.findall(r"^rule (\w+):$", log, re.M))
    local = set(re.findall(r"^localrule (\w+):$", log, re.M))
    assert remote and remote <= HEAVY, remote
    assert not remote & BOOKKEEPING
    assert BOOKKEEPING <= local, BOOKKEEPING - local
    submitted = re.findall(r"has been submitted with SLURM jobid (\d+)", log)
    assert len(submitted) >= len(remote) > 0
    # squeue, not sacct, told Snakemake the jobs had finished
    assert "Falling back to 'sacct'" not in log
