"""Splits, label schemes and model selection on synthetic data with a planted signal."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler

from graspqm.errors import InputError
from graspqm.learning.experiments import LABEL_SCHEMES, ExperimentSpec, group_specs, results_frame, study_specs
from graspqm.learning.models import run_experiment, select_labels
from graspqm.learning.splits import grouped_folds, grouped_split, random_split

SMALL = {"knn": {"n_neighbors": [5, 25]}, "tree": {"max_depth": [3, 6]}, "logistic": {"C": [1.0]},
         "svm": {"C": [1.0]}}


def _spec(clf="knn", scheme="binary", split="grouped", fset="seven", **kw):
    return ExperimentSpec(table="beyond", dataset="synthetic", label_scheme=scheme, feature_set=fset,
                          classifier=clf, grid=SMALL.get(clf, {}), split=split, **kw)


@pytest.mark.parametrize("seed", [0, 1, 7])
@pytest.mark.parametrize("label", ["binary", "category"])
def test_grouped_split_puts_no_grasp_on_both_sides(synthetic_dataset, seed, label):
    tr, te = grouped_split(synthetic_dataset, label, test_size=0.2, seed=seed)
    ids = synthetic_dataset["grasp_id"].to_numpy()
    assert not set(ids[tr]) & set(ids[te])
    assert len(tr) + len(te) == len(synthetic_dataset)
    assert 0.1 < len(te) / len(synthetic_dataset) < 0.3
    # stratified as far as grouping allows: every class on both sides
    y = synthetic_dataset[label].to_numpy()
    assert set(y[te]) == set(y[tr]) == set(y)


def test_random_split_leaks_candidates_on_the_same_data(synthetic_dataset):
    tr, te = random_split(synthetic_dataset, "category", test_size=0.2, seed=0)
    ids = synthetic_dataset["grasp_id"].to_numpy()
    shared = set(ids[tr]) & set(ids[te])
    assert len(shared) > 0.5 * len(set(ids[te]))


def test_grouped_folds_keep_each_candidate_in_one_fold(synthetic_dataset):
    y = synthetic_dataset["binary"].to_numpy()
    groups = synthetic_dataset["grasp_id"].to_numpy()
    folds = grouped_folds(y, groups, n_splits=4, seed=3)
    assert len(folds) == 4
    seen = np.zeros(len(y), dtype=int)
    for tr, te in folds:
        assert not set(groups[tr]) & set(groups[te])
        seen[te] += 1
    assert (seen == 1).all()  # every row tested exactly once


def test_grouped_folds_refuse_fewer_candidates_than_folds():
    with pytest.raises(InputError, match="fewer than the 5 folds"):
        grouped_folds(np.array(["a", "b", "a"]), np.array([1, 2, 3]), 5, 0)


@pytest.mark.parametrize("scheme", ["robust_vs_fragile", "robust_vs_futile"])
def test_two_class_readings_keep_only_their_clusters(synthetic_dataset, scheme):
    rows, y = select_labels(synthetic_dataset, scheme)
    assert set(y) == set(LABEL_SCHEMES[scheme])
    expected = synthetic_dataset["category"].isin(LABEL_SCHEMES[scheme]).sum()
    assert len(rows) == expected < len(synthetic_dataset)


def test_run_experiment_beats_the_majority_baseline_on_planted_data(synthetic_dataset):
    r = run_experiment(synthetic_dataset, _spec("logistic", calibrate=True), seed=0, cv_folds=3)
    assert r.test_accuracy > r.baseline_accuracy + 0.15
    assert r.cv_mean > 0.7 and r.balanced_accuracy > 0.7 and r.macro_f1 > 0.7
    assert r.confusion.to_numpy().sum() == r.n_test
    assert list(r.confusion.index) == ["stable", "unstable"]
    assert r.split_kind == "grouped" and not r.leaky
    # scaling is fitted inside the pipeline, on training folds only
    assert isinstance(r.estimator, Pipeline) and isinstance(r.estimator.steps[0][1], StandardScaler)
    # calibrated success probability: a proper score, better than always saying 0.5
    assert 0.0 <= r.brier < 0.2
    p = r.model.predict_proba(r.input_example)
    assert p.shape == (5, 2) and np.allclose(p.sum(axis=1), 1.0)


def test_run_experiment_records_every_grid_point_and_the_best(synthetic_dataset):
    r = run_experiment(synthetic_dataset, _spec("tree", scheme="category3"), seed=0, cv_folds=3)
    assert len(r.cv_results) == 2
    assert r.best_params["max_depth"] in (3, 6)
    assert r.cv_mean == pytest.approx(r.cv_results["mean_test_score"].max())
    assert r.n_train + r.n_test == len(synthetic_dataset)
    assert np.isnan(r.brier)  # no calibration outside the binary scheme
    assert r.test_accuracy > r.baseline_accuracy


def test_run_experiment_is_seeded(synthetic_dataset):
    a = run_experiment(synthetic_dataset, _spec("tree"), seed=5, cv_folds=3)
    b = run_experiment(synthetic_dataset, _spec("tree"), seed=5, cv_folds=3)
    assert (a.test_accuracy, a.cv_mean, a.best_params) == (b.test_accuracy, b.cv_mean, b.best_params)


def test_random_split_inflates_accuracy_over_the_grouped_split(synthetic_dataset):
    # Executions of a candidate share its features and, for category3, its label:
    # a row-wise split hands the classifier its test answers.
    grid = {"n_neighbors": [1]}
    grouped = run_experiment(synthetic_dataset, ExperimentSpec("beyond", "s", "category3", "seven", "knn", grid),
                             seed=0, cv_folds=3)
    leaky = run_experiment(synthetic_dataset, ExperimentSpec("beyond", "s", "category3", "seven", "knn", grid,
                                                             split="random"), seed=0, cv_folds=3)
    assert leaky.leaky and leaky.split_kind == "random"
    assert leaky.test_accuracy > 0.97
    assert leaky.test_accuracy > grouped.test_accuracy + 0.15


def test_leave_one_object_out_tests_every_object_once(synthetic_dataset):
    r = run_experiment(synthetic_dataset, _spec("logistic", split="logo"), seed=0, cv_folds=3)
    assert sorted(r.per_group["object"]) == sorted(synthetic_dataset["object"].unique())
    assert r.per_group["n_test"].sum() == r.n_test == len(synthetic_dataset)
    assert r.test_accuracy > r.baseline_accuracy + 0.15


def test_single_metric_feature_set_uses_that_column_only(synthetic_dataset):
    r = run_experiment(synthetic_dataset, _spec("knn", scheme="category3", fset="Q_A1"), seed=0, cv_folds=3)
    assert list(r.input_example.columns) == ["Q_A1_norm"]


def test_bad_specs_and_data_are_input_errors(synthetic_dataset):
    with pytest.raises(InputError, match="classifier"):
        ExperimentSpec("beyond", "s", "binary", "seven", "perceptron")
    with pytest.raises(InputError, match="label scheme"):
        ExperimentSpec("beyond", "s", "stable", "seven", "knn")
    with pytest.raises(InputError, match="feature set"):
        ExperimentSpec("beyond", "s", "binary", "Q_Z9", "knn")
    one_class = synthetic_dataset[synthetic_dataset["binary"] == "stable"]
    with pytest.raises(InputError, match="1 class"):
        run_experiment(one_class, _spec("knn"), seed=0, cv_folds=3)
    broken = synthetic_dataset.copy()
    broken.loc[3, "Q_B2_norm"] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        run_experiment(broken, _spec("knn"), seed=0, cv_folds=3)


def test_study_specs_cover_the_paper_and_beyond_without_duplicates():
    specs = study_specs(table1_dataset="barrett", table2_dataset="combined",
                        beyond_datasets=["barrett", "sdh", "combined"], max_train_rows={"svm": 3000})
    names = [s.name for s in specs]
    assert len(names) == len(set(names))
    t1 = [s for s in specs if s.table == "table1"]
    assert len(t1) == 7 * 3 * 2 * 2  # metrics x label schemes x paper classifiers x splits
    t2 = [s for s in specs if s.table == "table2"]
    assert len(t2) == 2 * 2 * 2  # schemes x paper classifiers x splits
    beyond = [s for s in specs if s.table == "beyond"]
    assert {s.classifier for s in beyond} >= {"random_forest", "gradient_boosting", "svm", "logistic", "mlp"}
    assert {s.split for s in beyond} == {"grouped", "logo"}
    assert all(s.calibrate == (s.label_scheme == "binary") for s in specs)
    assert all(s.max_train_rows == (3000 if s.classifier == "svm" else None) for s in specs)
    jobs = group_specs(specs)
    assert sum(map(len, jobs.values())) == len(specs)
    # Table I's single-metric experiments share one job per (dataset, scheme)
    assert len(jobs[("barrett", "category3", "single_metrics")]) == 7 * 2 * 2  # metrics x classifiers x splits
    assert ExperimentSpec.from_dict(specs[0].to_dict()) == specs[0]
    assert len(set(specs)) == len(specs)  # hashable despite the dict grid


def test_results_frame_has_one_row_per_result(synthetic_dataset):
    r = run_experiment(synthetic_dataset, _spec("knn"), seed=0, cv_folds=3)
    df = results_frame([r, r])
    assert len(df) == 2
    for c in ("table", "dataset", "label_scheme", "feature_set", "classifier", "split", "cv_mean", "cv_std",
              "test_accuracy", "baseline_accuracy", "balanced_accuracy", "macro_f1", "brier"):
        assert c in df.columns
    assert isinstance(df["best_params"].iloc[0], str)
    assert pd.api.types.is_bool_dtype(df["leaky"])
