"""What the workflow imports when it parses (Snakefile, workflow/rules/*.smk) stays light: no
scikit-learn, scipy.stats or MLflow (about a second each, paid by every Snakemake start and, on a
cluster, by every job; pybullet's import is milliseconds)."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
# the same list benchmarks/bench_parse.py times
_spec = importlib.util.spec_from_file_location("bench_parse", REPO / "benchmarks" / "bench_parse.py")
bench_parse = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench_parse)


def test_the_workflows_parse_imports_no_heavy_library():
    mods = bench_parse.parse_time_modules()
    assert "graspqm.learning.experiments" in mods and "graspqm.configcheck" in mods
    code = ("import json, sys\n" + "".join(f"import {m}\n" for m in mods)
            + "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in "
              "('sklearn', 'mlflow') or m.startswith('scipy.stats'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert json.loads(out.strip().splitlines()[-1]) == []
