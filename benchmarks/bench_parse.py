"""What a Snakemake start costs: the workflow parsed and its DAG built, nothing run.

Every ``snakemake`` call parses the Snakefile and the rule files (and imports what they import);
on a cluster, every job does it twice (the job, then the rule's ``srun`` step), so this is paid
by every job. The figure: the wall and CPU seconds of ``snakemake -n --quiet`` on a finished
working directory of the tiny config (nothing to do, so nothing but the start), the median
over ``--repeat`` runs, beside the import of the graspqm modules the Snakefile and the rule files
import (``python -c "import ..."``).

    .venv/bin/python benchmarks/bench_parse.py WORKDIR [--repeat 7] [--out benchmarks/results/parse.md]

WORKDIR: a finished run of config/tiny.yaml (e.g. ``snakemake --cores 2 --configfile config/tiny.yaml -d WORKDIR``).
"""

from __future__ import annotations

import argparse
import platform
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO / "src"))

from bench_simulation import git_commit, write_results  # noqa: E402
from graspqm.tables import markdown_table  # noqa: E402


def timed(cmd: list[str]) -> tuple[float, float]:
    """Wall and CPU (user + system, of the child) seconds of one run of ``cmd``; it must succeed."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def parse_time_modules() -> list[str]:
    """The graspqm modules the Snakefile and the rule files import at their top level."""
    mods = []
    for f in [REPO / "Snakefile", *sorted((REPO / "workflow" / "rules").glob("*.smk"))]:
        mods += re.findall(r"^(?:from|import) (graspqm[\w.]*)", f.read_text(), re.M)
    return sorted(set(mods))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("workdir", type=Path)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results" / "parse.md")
    args = ap.parse_args(argv)
    snakemake = str(Path(sys.executable).with_name("snakemake"))
    mods = parse_time_modules()
    cases = {
        "snakemake -n (tiny config, nothing to do)": [snakemake, "-n", "--quiet", "all", "--cores", "1",
                                                     "--configfile", "config/tiny.yaml", "-d", str(args.workdir)],
        "import of the parse-time graspqm modules": [sys.executable, "-c", "; ".join(f"import {m}" for m in mods)],
        "python -c pass": [sys.executable, "-c", "pass"],
    }
    rows = []
    for name, cmd in cases.items():
        runs = np.array([timed(cmd) for _ in range(args.repeat)])
        rows.append({"what": name, "wall_s_median": round(float(np.median(runs[:, 0])), 2),
                     "wall_s_min": round(float(runs[:, 0].min()), 2), "cpu_s_median": round(float(np.median(runs[:, 1])), 2),
                     "runs": args.repeat})
        print(rows[-1])
    df = pd.DataFrame(rows)
    commit, dirty = git_commit()
    text = "\n".join([
        "# What a Snakemake start costs", "",
        f"`benchmarks/bench_parse.py {args.workdir} --repeat {args.repeat}` at commit {commit}"
        f"{' (with uncommitted changes)' if dirty else ''} on {platform.node()}, {platform.processor() or platform.machine()}, "
        f"CPython {platform.python_version()}. The parse-time modules: {', '.join(mods)}.", "",
        markdown_table(df), ""])
    write_results(text, df, commit, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
