"""Cluster labels (docs/models.md) on hand-made executions."""

from __future__ import annotations

import pandas as pd
import pytest

from graspqm.errors import InputError
from graspqm.labels import SEVEN_NORM, build_dataset, label_clusters, label_summary


def _ex(grasp_id: str, outcomes: list[str], obj: str = "box", hand: str = "barrett") -> pd.DataFrame:
    return pd.DataFrame({
        "grasp_id": grasp_id, "hand": hand, "object": obj, "trial": range(len(outcomes)), "stable_pose": 0,
        "weight_variant": "light", "outcome": outcomes,
        "failure_mode": ["" if o == "stable" else ("approach_collision" if o == "excluded" else "dropped_during_hold")
                         for o in outcomes],
    })


def _metrics(ids: list[str]) -> pd.DataFrame:
    df = pd.DataFrame({"grasp_id": ids})
    for i, c in enumerate(SEVEN_NORM):
        df[c] = [0.1 * (i + 1) + 0.01 * k for k in range(len(ids))]
    df["epsilon_norm"] = 0.5
    df["force_closure"] = True
    df["n_contacts"] = 3
    df["family"] = ["power", "precision", "antipodal"] * (len(ids) // 3) + ["precision"] * (len(ids) % 3)
    for f in ("power", "precision", "antipodal"):
        df[f"family_{f}"] = (df["family"] == f).astype(int)
    return df


@pytest.fixture
def executions() -> pd.DataFrame:
    return pd.concat([
        _ex("g:box:0", ["stable", "stable", "stable"]),                 # robust
        _ex("g:box:1", ["unstable", "unstable"]),                       # futile
        _ex("g:box:2", ["stable", "unstable", "stable", "stable"]),     # mixed -> fragile
        _ex("g:box:3", ["stable", "excluded", "excluded"]),             # excluded do not vote -> robust
        _ex("g:mug:4", ["excluded", "excluded"], obj="mug"),            # all excluded: no rows, counted
        _ex("g:mug:5", ["unstable", "excluded", "stable"], obj="mug"),  # fragile, 2 voting rows
    ], ignore_index=True)


def test_mixed_cluster_is_fragile_for_every_execution(executions):
    lab = label_clusters(executions)
    g2 = lab[lab["grasp_id"] == "g:box:2"]
    assert len(g2) == 4
    assert set(g2["category"]) == {"fragile"}
    # the binary label keeps each execution's own outcome
    assert g2["binary"].tolist() == ["stable", "unstable", "stable", "stable"]


def test_homogeneous_clusters_are_robust_or_futile(executions):
    lab = label_clusters(executions).drop_duplicates("grasp_id").set_index("grasp_id")["category"]
    assert lab["g:box:0"] == "robust"
    assert lab["g:box:1"] == "futile"


def test_excluded_executions_do_not_vote_and_yield_no_rows(executions):
    lab = label_clusters(executions)
    g3 = lab[lab["grasp_id"] == "g:box:3"]
    assert len(g3) == 1 and g3["category"].item() == "robust"
    assert (lab["cluster_size"][lab["grasp_id"] == "g:mug:5"] == 2).all()
    assert "excluded" not in set(lab["binary"])
    assert len(lab) == (executions["outcome"] != "excluded").sum()


def test_all_excluded_cluster_yields_no_rows_and_is_counted(executions):
    lab = label_clusters(executions)
    assert "g:mug:4" not in set(lab["grasp_id"])
    summary = label_summary(executions, lab)["labels"].set_index(["hand", "object"])
    assert summary.loc[("barrett", "mug"), "all_excluded_clusters"] == 1
    assert summary.loc[("barrett", "box"), "all_excluded_clusters"] == 0
    assert summary.loc[("barrett", "TOTAL"), "candidates"] == 6


def test_summary_counts_clusters_executions_and_failure_modes(executions):
    out = label_summary(executions)
    t = out["labels"].set_index(["hand", "object"])
    box = t.loc[("barrett", "box")]
    assert (box["robust_clusters"], box["fragile_clusters"], box["futile_clusters"]) == (2, 1, 1)
    assert (box["robust_executions"], box["fragile_executions"], box["futile_executions"]) == (4, 4, 2)
    assert (box["stable_executions"], box["unstable_executions"], box["excluded_executions"]) == (7, 3, 2)
    total = t.loc[("barrett", "TOTAL")]
    assert total["excluded_executions"] == (executions["outcome"] == "excluded").sum() == 5
    assert out["labels"]["object"].iloc[-1] == "TOTAL"
    modes = out["excluded"]
    assert modes["executions"].sum() == 5
    assert set(modes["failure_mode"]) == {"approach_collision"}


def test_unknown_outcome_is_an_input_error_naming_the_value(executions):
    bad = executions.copy()
    bad.loc[0, "outcome"] = "dropped"
    with pytest.raises(InputError, match="dropped"):
        label_clusters(bad)


def test_build_dataset_joins_features_and_keeps_every_voting_execution(executions):
    ids = sorted(executions["grasp_id"].unique())
    dataset, summary = build_dataset([executions], [_metrics(ids)])
    assert len(dataset) == (executions["outcome"] != "excluded").sum()
    assert list(dataset.columns[:6]) == ["grasp_id", "hand", "object", "trial", "stable_pose", "weight_variant"]
    for c in (*SEVEN_NORM, "epsilon_norm", "force_closure", "n_contacts", "binary", "category"):
        assert c in dataset.columns
    # features are the candidate's: equal within a cluster, taken from its metrics row
    g2 = dataset[dataset["grasp_id"] == "g:box:2"]
    assert g2["Q_A1_norm"].nunique() == 1
    assert g2["Q_A1_norm"].iloc[0] == pytest.approx(0.1 + 0.01 * ids.index("g:box:2"))
    assert "labels" in summary and "excluded" in summary


def test_build_dataset_labels_a_cluster_split_over_two_tables_as_one(executions):
    a = _ex("g:box:9", ["stable", "stable"])
    b = _ex("g:box:9", ["unstable"])
    dataset, _ = build_dataset([a, b], [_metrics(["g:box:9"])])
    assert set(dataset["category"]) == {"fragile"}


def test_build_dataset_raises_for_an_executed_grasp_without_metrics(executions):
    ids = sorted(executions["grasp_id"].unique())
    ids.remove("g:box:1")
    with pytest.raises(InputError, match="g:box:1"):
        build_dataset([executions], [_metrics(ids)])


def test_build_dataset_raises_for_repeated_metrics_rows(executions):
    ids = sorted(executions["grasp_id"].unique())
    m = _metrics(ids)
    with pytest.raises(InputError, match="repeated"):
        build_dataset([executions], [m, m.head(1)])


def test_wilson_interval_matches_hand_computed_values():
    from graspqm.labels import wilson_interval

    lo, hi = wilson_interval([8, 5, 0], [8, 10, 4])
    # 8/8: lower = 1 / (1 + z^2/8) with z = 1.95996; 5/10: 0.5 -+ 0.2634; 0/4: upper = (z^2/4) / (1 + z^2/4)
    assert lo == pytest.approx([0.6756, 0.2366, 0.0], abs=1e-4)
    assert hi == pytest.approx([1.0, 0.7634, 0.4899], abs=1e-4)
    lo90, _ = wilson_interval([8], [8], confidence=0.90)
    assert lo90[0] == pytest.approx(1 / (1 + 1.644854**2 / 8), abs=1e-6)


def test_dataset_rows_carry_votes_success_rate_and_interval(executions):
    ids = sorted(executions["grasp_id"].unique())
    dataset, _ = build_dataset([executions], [_metrics(ids)])
    g2 = dataset[dataset["grasp_id"] == "g:box:2"]
    assert set(g2["votes"]) == {4} and g2["success_rate"].iloc[0] == pytest.approx(0.75)
    assert g2["ci_low"].iloc[0] < 0.75 < g2["ci_high"].iloc[0]
    assert {"gravity_tilt_deg", "votes", "success_rate", "ci_low", "ci_high"} <= set(dataset.columns)


def _policy_rows():
    # one noisy trial that touched on the way and held when run on; one dropped while closing;
    # a nominal collision; a broken simulation; two plain votes
    return pd.DataFrame({
        "grasp_id": "g:box:7", "hand": "barrett", "object": "box", "trial": range(6), "stable_pose": 0,
        "weight_variant": "light", "nominal": [False, False, True, False, False, False],
        "outcome": ["excluded", "excluded", "excluded", "excluded", "stable", "stable"],
        "failure_mode": ["approach_collision", "dropped_while_closing", "table_collision", "unstable_simulation",
                         "", ""],
        "final_outcome": ["stable", "excluded", "excluded", "excluded", "stable", "stable"],
    })


def test_outcome_policy_scores_run_on_trials_and_dropped_while_closing_as_unstable():
    from graspqm.labels import voting_outcome

    ex = _policy_rows()
    assert list(voting_outcome(ex, "paper")) == list(ex["outcome"])
    assert list(voting_outcome(ex, "outcome")) == ["stable", "unstable", "excluded", "excluded", "stable", "stable"]
    paper = label_clusters(ex, policy="paper")
    outcome = label_clusters(ex, policy="outcome")
    assert set(paper["category"]) == {"robust"} and set(paper["votes"]) == {2}
    assert set(outcome["category"]) == {"fragile"} and set(outcome["votes"]) == {4}
    with pytest.raises(InputError, match="exclusion_policy"):
        label_clusters(ex, policy="lenient")


def test_clusters_short_of_min_votes_are_left_out_and_counted(executions):
    ids = sorted(executions["grasp_id"].unique())
    dataset, summary = build_dataset([executions], [_metrics(ids)], min_votes=3)
    # votes: box:0 3, box:1 2, box:2 4, box:3 1, mug:4 0, mug:5 2 -> box:1, box:3 and mug:5 are short
    assert set(dataset["grasp_id"]) == {"g:box:0", "g:box:2"}
    lab = summary["labels"].set_index(["hand", "object"])
    assert lab.loc[("barrett", "box"), "short_clusters"] == 2
    assert lab.loc[("barrett", "mug"), "short_clusters"] == 1
    assert lab.loc[("barrett", "mug"), "all_excluded_clusters"] == 1
    assert lab.loc[("barrett", "TOTAL"), "short_clusters"] == 3


def test_build_dataset_logs_the_short_cluster_count(executions, tmp_path, caplog):
    import logging

    from graspqm.io import write_parquet
    from graspqm.stages.labels import run_build_dataset

    ids = sorted(executions["grasp_id"].unique())
    write_parquet(executions, tmp_path / "ex.parquet")
    write_parquet(_metrics(ids), tmp_path / "m.parquet")
    with caplog.at_level(logging.INFO):
        ds, _ = run_build_dataset([tmp_path / "ex.parquet"], [tmp_path / "m.parquet"], tmp_path / "d.parquet",
                                  tmp_path / "l.parquet", tmp_path / "x.parquet", min_votes=3,
                                  log=logging.getLogger("test_labels"))
    assert "barrett: 3 of 6 clusters left out with fewer than min_votes 3 votes" in caplog.text
    assert (ds["votes"] >= 3).all()


def test_settle_fragile_keeps_fragile_clusters_below_min_votes(executions):
    ids = sorted(executions["grasp_id"].unique())
    dataset, summary = build_dataset([executions], [_metrics(ids)], min_votes=3, settle_fragile=True)
    # mug:5 (stable + unstable, 2 votes) is Fragile whatever more votes say: kept; box:1 and box:3 stay short
    assert set(dataset["grasp_id"]) == {"g:box:0", "g:box:2", "g:mug:5"}
    assert summary["labels"].set_index(["hand", "object"]).loc[("barrett", "TOTAL"), "short_clusters"] == 2


def _rounds_rows():
    # one cluster, one pose and variant, draws 0..5: the paper policy gets votes in draws 0, 2, 4, 5
    # (1 and 3 touched on the way); run on, draw 1 held and draw 3 dropped
    return pd.DataFrame({
        "grasp_id": "g:box:8", "hand": "barrett", "object": "box", "trial": range(6), "stable_pose": 0,
        "weight_variant": "light", "noise_draw": range(6), "nominal": [True] + [False] * 5,
        "outcome": ["stable", "excluded", "stable", "excluded", "stable", "unstable"],
        "failure_mode": ["", "approach_collision", "", "approach_collision", "", "slipped_during_lift"],
        "final_outcome": ["stable", "stable", "stable", "unstable", "stable", "unstable"],
    })


def test_each_policy_counts_the_rounds_up_to_where_it_had_enough_votes():
    from graspqm.labels import voting_outcome
    from graspqm.perturbations import Perturbations

    ex = _rounds_rows()
    rule = Perturbations(samples=2, min_votes=3)
    # paper: votes after draws 0..5 = 1,1,2,2,3,4 -> enough after draw 4 (3 votes): draw 5 not counted
    assert list(voting_outcome(ex, "paper", rule=rule)) == ["stable", "excluded", "stable", "excluded", "stable",
                                                            "excluded"]
    # outcome: 1,2,3 -> enough after draw 2 (>= samples 2 rounds, 3 votes): draws 3..5 not counted
    assert list(voting_outcome(ex, "outcome", rule=rule)) == ["stable", "stable", "stable", "excluded", "excluded",
                                                              "excluded"]
    # without the rule every round counts (the outcome policy then sees draw 3's drop and draw 5's slip)
    assert list(voting_outcome(ex, "outcome")) == ["stable", "stable", "stable", "unstable", "stable", "unstable"]
    lab = label_clusters(ex, policy="outcome", min_votes=3, rule=rule)
    assert set(lab["category"]) == {"robust"} and set(lab["votes"]) == {3}
    # samples counts too: with 4 planned rounds the outcome policy counts draws 0..3
    assert list(voting_outcome(ex, "outcome", rule=Perturbations(samples=4, min_votes=3)))[:5] == [
        "stable", "stable", "stable", "unstable", "excluded"]
    # two clusters are counted apart, whatever the row order
    both = pd.concat([ex, ex.assign(grasp_id="g:box:9")]).sample(frac=1.0, random_state=1)
    got = pd.Series(voting_outcome(both, "outcome", rule=rule), index=both.index)
    assert (got[both["grasp_id"] == "g:box:9"].sort_index() == got[both["grasp_id"] == "g:box:8"].sort_index()).all()


def test_the_summary_counts_rounds_a_policy_does_not_count_apart_from_its_exclusions():
    from graspqm.perturbations import Perturbations

    ex = _rounds_rows()
    rule = Perturbations(samples=2, min_votes=3)
    paper = label_summary(ex, policy="paper", min_votes=3, rule=rule)["labels"].set_index("object").loc["box"]
    outcome = label_summary(ex, policy="outcome", min_votes=3, rule=rule)["labels"].set_index("object").loc["box"]
    # paper counts draws 0-4 (2 of them excluded) and not draw 5; outcome counts draws 0-2, none excluded
    assert (paper["excluded_executions"], paper["uncounted_executions"]) == (2, 1)
    assert (outcome["excluded_executions"], outcome["uncounted_executions"]) == (0, 3)
    assert label_summary(ex, policy="outcome")["labels"].set_index("object").loc["box", "uncounted_executions"] == 0
