"""benchmarks/compare_executions.py on two tiny hand-made runs."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("compare_executions", REPO / "benchmarks/compare_executions.py")
ce = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ce)


def _run(root: Path, outcome_of_t2: str, steps_of_t1: int) -> Path:
    d = root / "results" / "barrett" / "box"
    d.mkdir(parents=True)
    pd.DataFrame({"grasp_id": ["g0", "g0", "g0"], "trial": [0, 1, 2], "outcome": ["stable", "excluded", outcome_of_t2],
                  "failure_mode": ["", "approach_collision", ""], "final_outcome": ["stable", "unstable", "stable"],
                  "steps": [600, steps_of_t1, 500], "step_seconds": [0.1, 0.1, 0.1]}).to_parquet(d / "executions.parquet")
    (root / "results" / "datasets").mkdir()
    pd.DataFrame({"grasp_id": ["g0"], "binary": ["stable"]}).to_parquet(root / "results/datasets/barrett.parquet")
    return root


def test_same_paper_outcomes_with_fewer_steps_pass_and_a_changed_outcome_fails(tmp_path, capsys):
    a = _run(tmp_path / "a", "stable", 700)
    b = _run(tmp_path / "b", "stable", 30)  # trial 1 cut short at its collision
    assert ce.main([str(a), str(b)]) == 0
    table, datasets = ce.compare_runs(a, b)
    tot = table.iloc[-1]
    assert (tot["ran_in_both"], tot["same_outcome"], tot["same_failure_mode"]) == (3, 3, 3)
    assert (tot["steps_a"], tot["steps_b"]) == (1800, 1130) and datasets == {"barrett": True}
    c = _run(tmp_path / "c", "unstable", 30)
    assert ce.main([str(a), str(c)]) == 1
    assert "| TOTAL | 0 | 0 | 3 | 2 |" in capsys.readouterr().out


def test_trials_are_matched_by_their_draw_not_their_number():
    """A larger max_draws renumbers trials (trial = slot x draws cap + k) without changing them."""
    ident = {"grasp_id": ["g0", "g0"], "stable_pose": [0, 1], "weight_variant": ["light", "light"],
             "noise_draw": [0, 0], "outcome": ["stable", "unstable"], "failure_mode": ["", "slipped_during_lift"],
             "final_outcome": ["stable", "unstable"], "steps": [600, 500], "step_seconds": [0.1, 0.1]}
    a = pd.DataFrame({**ident, "trial": [0, 16]})
    b = pd.concat([pd.DataFrame({**ident, "trial": [0, 48]}),
                   pd.DataFrame({**{k: [v[0]] for k, v in ident.items()}, "noise_draw": [20], "trial": [20]})])
    r = ce.compare_pair(a, b)
    assert (r["only_in_a"], r["only_in_b"], r["ran_in_both"], r["same_outcome"]) == (0, 1, 2, 2)


def test_labels_of_clusters_in_both_runs_and_of_new_ones(tmp_path):
    for run, rows in (("a", {"g0": "robust", "g1": "futile"}), ("b", {"g0": "robust", "g1": "fragile", "g2": "robust"})):
        d = tmp_path / run / "results" / "datasets"
        d.mkdir(parents=True)
        pd.DataFrame({"grasp_id": list(rows), "category": list(rows.values())}).to_parquet(d / "sdh.parquet")
        pd.DataFrame({"x": [1]}).to_parquet(d / "sdh_labels.parquet")  # summaries are not datasets
    t = ce.compare_labels(tmp_path / "a", tmp_path / "b")
    assert t["dataset"].tolist() == ["sdh"]
    r = t.iloc[0]
    assert (r["clusters_a"], r["clusters_b"], r["in_both"], r["same_category"], r["only_in_b"]) == (2, 3, 2, 1, 1)
    assert (r["robust_only_b"], r["robust_both"], r["fragile_both"]) == (1.0, 0.5, 0.5)
