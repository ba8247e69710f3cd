"""benchmarks/bench_solver.py: outcome differences against the reference run, split by direction."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("bench_solver", REPO / "benchmarks/bench_solver.py")
bs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bs)


def test_compare_counts_each_direction_over_trials_that_ran_physics_in_both():
    ref = pd.DataFrame({"grasp_id": ["g"] * 5, "trial": [0, 1, 2, 3, 4],
                        "outcome": ["stable", "stable", "unstable", "excluded", "stable"],
                        "steps": [10, 10, 10, 10, 10]})
    a = pd.DataFrame({"grasp_id": ["g"] * 6, "trial": [0, 1, 2, 3, 4, 5],
                      "outcome": ["unstable", "stable", "stable", "stable", "unstable", "stable"],
                      "steps": [10, 10, 10, 10, 0, 10]})
    c = bs.compare(a, ref)
    # trial 4 ran no physics here and trial 5 is not in the reference: neither is compared
    assert c["both_ran"] == 4
    assert c["differ"] == 3  # trials 0, 2 and 3
    assert c["to_stable"] == 1  # trial 0: unstable here, stable at the reference
    assert c["to_unstable"] == 1  # trial 2: stable here, unstable at the reference
    # trial 3 (excluded at the reference) differs but is a vote in neither direction
