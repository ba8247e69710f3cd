"""benchmarks/short_clusters.py on hand-made executions."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("short_clusters", REPO / "benchmarks/short_clusters.py")
sc = importlib.util.module_from_spec(spec)
spec.loader.exec_module(sc)


def _executions(gid: str, outcomes: list[str]) -> pd.DataFrame:
    return pd.DataFrame({"grasp_id": gid, "noise_draw": range(len(outcomes)), "outcome": outcomes,
                         "failure_mode": ["approach_collision" if o == "excluded" else "" for o in outcomes]})


def test_a_cluster_voting_in_every_round_is_labelled_and_one_never_voting_never_is():
    e = pd.concat([_executions("always", ["stable"] * 8),
                   _executions("never", ["excluded"] * 16),
                   _executions("half", ["stable", "excluded"] * 8)])
    c = sc.clusters(e)
    assert c.loc["always", "votes"] == 8 and c.loc["never", "votes"] == 0 and c.loc["half", "rounds"] == 16
    out = sc.projection(c, min_votes=8, caps=[16, 48])
    assert out["clusters"] == 3 and out["under_min_votes"] == 1  # "half" has exactly 8
    # "always" certainly, "never" never; "half" (rate 1/2) reaches 8 of 16 with P = 0.598, of 48 almost surely
    assert out["labelled_at_16"] == pytest.approx(1 + 0.5982, abs=1e-3)
    assert out["labelled_at_48"] == pytest.approx(2.0, abs=1e-3)


def test_infeasible_rows_are_not_executions_run():
    e = pd.concat([_executions("g", ["stable"] * 4),
                   pd.DataFrame({"grasp_id": ["g"] * 3, "noise_draw": [0, 1, 2], "outcome": ["excluded"] * 3,
                                 "failure_mode": ["infeasible_pose"] * 3})])
    c = sc.clusters(e)
    assert (c.loc["g", "executions"], c.loc["g", "votes"]) == (4, 4)
