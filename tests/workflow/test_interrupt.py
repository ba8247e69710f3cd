"""A tiny run interrupted mid-simulation (Ctrl-C, SIGTERM, kill -9 of its process group) is finished by
the README's commands and gives the same tables as an uninterrupted run."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from tests.cluster.compare_runs import differences

from .conftest import REPO, SNAKEMAKE

pytestmark = pytest.mark.workflow

# The README's local command on the tiny config (the default profile supplies the rest).
README_RUN = [SNAKEMAKE, "--cores", "2", "--configfile", str(REPO / "config/tiny.yaml")]


def _as_a_terminal_runs_it() -> None:
    """A terminal's foreground job takes Ctrl-C and SIGTERM by default; a test process started in the
    background of a non-interactive shell (``cmd &``) has SIGINT ignored, and its children would inherit that."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def start(workdir: Path) -> subprocess.Popen:
    """The README's command in its own process group, as a terminal would run it."""
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("MLFLOW_TRACKING_URI", None)
    return subprocess.Popen(README_RUN + ["-s", str(REPO / "Snakefile"), "-d", str(workdir)], cwd=workdir, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
                            preexec_fn=_as_a_terminal_runs_it)


def interrupt_mid_simulation(workdir: Path, sig: int) -> tuple[str, list[Path]]:
    """Start a run, send ``sig`` to its process group as soon as a simulation shard is simulating (its log
    has its first line: Snakemake creates the log file before it starts the job); (output, the shards that
    were simulating then). Every process of the group must be gone within 60 s."""
    shard_logs = workdir / "logs/simulate_shard"
    for f in shard_logs.rglob("*.log") if shard_logs.exists() else []:
        f.unlink()
    proc = start(workdir)
    running = []
    deadline = time.monotonic() + 600
    while not running and time.monotonic() < deadline and proc.poll() is None:
        logs = sorted(shard_logs.rglob("*.log")) if shard_logs.exists() else []
        running = [f for f in logs if "candidates" in f.read_text() and "done" not in f.read_text()]
        time.sleep(0.1)
    assert running, f"no simulation shard started:\n{proc.communicate()[0][-3000:]}"
    os.killpg(proc.pid, sig)
    out, _ = proc.communicate(timeout=120)
    for _ in range(120):  # nothing of the run keeps going: every process of its group has exited
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.5)
    else:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail(f"processes of the run still alive 60 s after signal {sig}")
    shards = [workdir / "results" / p.relative_to(shard_logs).parent / "executions" / p.name.replace(".log", ".parquet")
              for p in running]
    return out, shards


def test_interrupted_runs_are_finished_by_the_readme_commands(tiny_run, tmp_path):
    workdir = tmp_path

    # Ctrl-C (SIGINT to the terminal's process group): the rerun must not stop on IncompleteFilesException.
    out, shards = interrupt_mid_simulation(workdir, signal.SIGINT)
    assert "workflow specific profile" in out and "profiles/default" in out, out[-2000:]  # loaded by itself
    assert not any(s.exists() for s in shards), "the interrupted shard finished anyway"

    # SIGTERM: the jobs stop too (no shard runs on to its end), and the next rerun starts cleanly.
    out, shards = interrupt_mid_simulation(workdir, signal.SIGTERM)
    assert "IncompleteFilesException" not in out
    assert not any(s.exists() for s in shards), "a shard ran to its end after SIGTERM"

    # kill -9 of the whole group: the lock stays behind, and Snakemake says what to do.
    out, _ = interrupt_mid_simulation(workdir, signal.SIGKILL)
    locked = subprocess.run(README_RUN + ["-s", str(REPO / "Snakefile"), "-d", str(workdir)], cwd=workdir,
                            capture_output=True, text=True)
    assert locked.returncode != 0 and "--unlock" in locked.stdout + locked.stderr

    # The README's recovery: unlock, then the same command again.
    unlock = subprocess.run([SNAKEMAKE, "--unlock", "-s", str(REPO / "Snakefile"), "-d", str(workdir)],
                            cwd=workdir, capture_output=True, text=True)
    assert unlock.returncode == 0, unlock.stderr[-2000:]
    proc = start(workdir)
    out, _ = proc.communicate(timeout=1800)
    assert proc.returncode == 0, out[-4000:]

    compared, problems = differences(tiny_run[0], workdir)
    assert not problems, problems
    assert any("datasets/combined.parquet" in c for c in compared)
