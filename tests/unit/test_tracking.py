"""MLflow tracking on a temporary SQLite store: runs, params, metrics, artifacts, models, child runs."""

from __future__ import annotations

import json

import mlflow
import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from graspqm.errors import InputError
from graspqm.learning.experiments import ExperimentSpec
from graspqm.learning.models import run_experiment
from graspqm.stages.models import select_and_log
from graspqm.tracking import (
    LIVE_FILTER,
    MODEL_URI_TAG,
    RunContext,
    git_commit,
    init_store,
    load_model,
    log_experiment,
    model_name,
    run_name,
    run_params,
    tracking_uri,
)

pytestmark = pytest.mark.filterwarnings("ignore::pandas.errors.Pandas4Warning")  # inside mlflow

PARAMS = ("classifier", "grid", "best_params", "dataset", "hands", "objects", "label_scheme", "features", "seed",
          "config_digest", "code_version", "split", "feature_set")
METRICS = ("cv_mean", "cv_std", "test_accuracy", "balanced_accuracy", "macro_f1", "baseline_accuracy")
TAGS = ("table", "split_kind", "dataset", "study", "label_scheme", "classifier")


@pytest.fixture(scope="module")
def store(tmp_path_factory, synthetic_dataset):
    """A store with two logged experiments: binary kNN (calibrated) and category3 tree."""
    root = tmp_path_factory.mktemp("results")
    uri = f"sqlite:///{root}/mlflow.db"
    exp_id = init_store(uri, "study-a", root / "mlartifacts")
    ctx = RunContext(uri=uri, experiment="study-a", study="study-a", hands=["barrett", "sdh"],
                     objects=sorted(synthetic_dataset["object"].unique()), config_digest="0123abcd")
    specs = [
        ExperimentSpec("table2", "combined", "binary", "seven", "knn", {"n_neighbors": [5, 25]}, calibrate=True),
        ExperimentSpec("table2", "combined", "category3", "seven", "tree", {"max_depth": [3, 5, None]}),
    ]
    result = run_experiment(synthetic_dataset, specs[0], seed=0, cv_folds=3)
    logged = [(specs[0], result, log_experiment(result, specs[0], ctx))]
    frame = select_and_log(synthetic_dataset, specs[1:], ctx, seed=0, cv_folds=3)
    result = run_experiment(synthetic_dataset, specs[1], seed=0, cv_folds=3)  # seeded: the same as logged
    logged.append((specs[1], result, frame["run_id"].iloc[0]))
    return dict(root=root, uri=uri, exp_id=exp_id, ctx=ctx, logged=logged, frame=frame)


def _parents(store):
    client = MlflowClient(tracking_uri=store["uri"])
    runs = client.search_runs([store["exp_id"]], max_results=1000)
    return client, [r for r in runs if "mlflow.parentRunId" not in r.data.tags], runs


def test_tracking_uri_prefers_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    assert tracking_uri(tmp_path) == f"sqlite:///{tmp_path.resolve()}/mlflow.db"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "http://127.0.0.1:5000")
    assert tracking_uri(tmp_path) == "http://127.0.0.1:5000"


def test_init_store_is_idempotent_and_places_artifacts(store):
    again = init_store(store["uri"], "study-a", store["root"] / "elsewhere")
    assert again == store["exp_id"]
    exp = MlflowClient(tracking_uri=store["uri"]).get_experiment(store["exp_id"])
    assert exp.artifact_location == (store["root"] / "mlartifacts").resolve().as_uri()


def test_one_parent_run_per_experiment_with_every_param_metric_and_tag(store):
    mlflow.set_tracking_uri(store["uri"])
    df = mlflow.search_runs(experiment_ids=[store["exp_id"]], filter_string="tags.table = 'table2'")
    parents = df[df["tags.mlflow.parentRunId"].isna()] if "tags.mlflow.parentRunId" in df else df
    assert len(parents) == 2
    for spec, result, run_id in store["logged"]:
        row = parents[parents["run_id"] == run_id].iloc[0]
        for p in PARAMS:
            assert isinstance(row[f"params.{p}"], str) and row[f"params.{p}"] != "", p
        for m in METRICS:
            assert row[f"metrics.{m}"] == pytest.approx(getattr(result, m)), m
        for t in TAGS:
            assert row[f"tags.{t}"], t
        assert row["tags.mlflow.runName"] == run_name(spec)
        assert row["tags.graspqm.key"] == spec.name and row["tags.graspqm.superseded"] == "false"
        if git_commit():
            assert row["tags.mlflow.source.git.commit"] == git_commit()
        assert json.loads(row["params.best_params"]) == result.best_params
        assert json.loads(row["params.hands"]) == ["barrett", "sdh"]
        assert row["params.config_digest"] == "0123abcd"
    binary = parents[parents["params.label_scheme"] == "binary"].iloc[0]
    assert 0 <= binary["metrics.brier"] < 0.25
    cat3 = parents[parents["params.label_scheme"] == "category3"].iloc[0]
    assert np.isnan(cat3.get("metrics.brier", np.nan))


def test_runs_carry_cv_table_and_confusion_matrix_artifacts(store):
    client, parents, _ = _parents(store)
    for run in parents:
        names = {a.path for a in client.list_artifacts(run.info.run_id)}
        assert {"cv_results.csv", "confusion_matrix.csv", "confusion_matrix.png"} <= names
        png = client.download_artifacts(run.info.run_id, "confusion_matrix.png", str(store["root"] / run.info.run_id))
        assert open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n"


def test_grid_points_are_child_runs_with_their_params_and_scores(store):
    client, parents, runs = _parents(store)
    for spec, result, run_id in store["logged"]:
        children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == run_id]
        assert len(children) == len(result.cv_results) == len(next(iter(spec.grid.values())))
        scores = sorted(c.data.metrics["mean_test_score"] for c in children)
        assert scores == pytest.approx(sorted(result.cv_results["mean_test_score"]))
        assert all(set(c.data.params) == set(spec.grid) for c in children)


def test_logged_model_loads_and_predicts_like_the_fitted_one(store, synthetic_dataset):
    client, _, _ = _parents(store)
    for spec, result, run_id in store["logged"]:
        X = synthetic_dataset[list(spec.features)].head(20)
        uri = client.get_run(run_id).data.tags[MODEL_URI_TAG]
        model = load_model(uri, tracking_uri=store["uri"])
        assert (model.predict(X) == result.model.predict(X)).all()
        by_run = load_model(f"runs:/{run_id}/{model_name(spec)}", tracking_uri=store["uri"])
        assert (by_run.predict(X) == result.model.predict(X)).all()
        pyfunc = mlflow.pyfunc.load_model(uri)
        assert pyfunc.metadata.signature is not None
        assert [c.name for c in pyfunc.metadata.get_input_schema().inputs] == list(spec.features)
        assert list(pyfunc.predict(X)) == list(result.model.predict(X))
    binary_model = load_model(client.get_run(store["logged"][0][2]).data.tags[MODEL_URI_TAG])
    assert hasattr(binary_model, "predict_proba")  # the calibrated success probability


def test_run_params_are_strings_within_mlflow_limits(store):
    spec, result, _ = store["logged"][0]
    params = run_params(result, spec, store["ctx"])
    assert all(isinstance(v, str) and len(v) <= 6000 for v in params.values())
    assert params["best.n_neighbors"] == str(result.best_params["n_neighbors"])


def test_logging_before_init_store_is_an_input_error(store, tmp_path):
    spec, result, _ = store["logged"][0]
    uri = f"sqlite:///{tmp_path}/fresh.db"
    ctx = RunContext(uri=uri, experiment="nobody-made-me", study="x", hands=["barrett"], objects=["box"])
    init_store(uri, "other", tmp_path / "art")
    with pytest.raises(InputError, match="init_store"):
        log_experiment(result, spec, ctx)


def test_load_model_names_a_path_that_is_not_a_model(tmp_path):
    with pytest.raises(InputError, match="MLmodel"):
        load_model(tmp_path)


def test_select_and_log_returns_results_rows_with_run_and_model(store):
    frame = store["frame"]
    assert len(frame) == 1
    row = frame.iloc[0]
    assert row["classifier"] == "tree" and row["label_scheme"] == "category3"
    assert row["model_uri"].startswith("models:/")
    assert row["test_accuracy"] == pytest.approx(store["logged"][1][1].test_accuracy)


def test_run_names_are_short_distinct_and_lead_with_what_differs():
    specs = [ExperimentSpec("table1", "barrett", "category3", f, c, {}, split=sp)
             for f in ("Q_A1", "Q_B1") for c in ("knn", "tree") for sp in ("grouped", "random")]
    names = [run_name(s) for s in specs]
    assert len(set(names)) == len(names)
    assert names[0] == "knn · category3 · Q_A1 · grouped · barrett"
    assert all(len(n) <= 60 for n in names)
    assert model_name(specs[0]) == "barrett-category3-Q_A1-knn-grouped"


def test_the_training_dataset_is_logged_as_a_run_input(store):
    client = MlflowClient(tracking_uri=store["uri"])
    for _, _, run_id in store["logged"][1:]:  # logged by select_and_log
        inputs = client.get_run(run_id).inputs.dataset_inputs
        assert len(inputs) == 1
        assert inputs[0].dataset.name == "combined"
        assert {t.key: t.value for t in inputs[0].tags}.get("mlflow.data.context") == "training"


def test_a_rerun_supersedes_the_runs_it_replaces(store, tmp_path, synthetic_dataset):
    uri = store["uri"]  # the module's store (a new one costs seconds of migrations), an experiment of its own
    exp_id = init_store(uri, "rerun", tmp_path / "mlartifacts")
    ctx = RunContext(uri=uri, experiment="rerun", study="rerun", hands=["barrett", "sdh"], objects=["box"])
    specs = [ExperimentSpec("table2", "combined", "binary", "seven", "tree", {"max_depth": [2]}),
             ExperimentSpec("table2", "combined", "binary", "seven", "logistic", {"C": [1.0]})]
    first = select_and_log(synthetic_dataset, specs, ctx, seed=0, cv_folds=2)
    second = select_and_log(synthetic_dataset, specs[:1], ctx, seed=0, cv_folds=2)  # the tree again
    client = MlflowClient(tracking_uri=uri)
    live = client.search_runs([exp_id], filter_string=LIVE_FILTER, max_results=100)
    live_parents = {r.info.run_id for r in live if "mlflow.parentRunId" not in r.data.tags}
    assert live_parents == {second["run_id"].iloc[0], first["run_id"].iloc[1]}  # new tree, untouched logistic
    old_tree = first["run_id"].iloc[0]
    assert client.get_run(old_tree).data.tags["graspqm.superseded"] == "true"
    children = client.search_runs([exp_id], filter_string=f"tags.`mlflow.parentRunId` = '{old_tree}'")
    assert len(children) == 1 and all(c.data.tags["graspqm.superseded"] == "true" for c in children)
    assert len(client.search_runs([exp_id], max_results=100)) == 2 + 2 + 2  # nothing deleted


def test_a_store_interrupted_while_it_is_created_leaves_nothing_half_made(tmp_path, monkeypatch):
    from mlflow.tracking import MlflowClient

    db = tmp_path / "mlflow" / "mlflow.db"
    uri = f"sqlite:///{db}"
    real = MlflowClient.search_experiments

    def killed(self, *a, **k):
        real(self, *a, **k)  # the schema is being written ...
        raise KeyboardInterrupt  # ... and the job is killed before it is renamed into place

    monkeypatch.setattr(MlflowClient, "search_experiments", killed)
    with pytest.raises(KeyboardInterrupt):
        init_store(uri, "interrupted")
    assert not db.exists() and list(db.parent.iterdir()) == []  # neither the store nor its scratch file
    monkeypatch.setattr(MlflowClient, "search_experiments", real)
    exp_id = init_store(uri, "interrupted")  # the rerun creates it whole
    assert MlflowClient(tracking_uri=uri).get_experiment(exp_id).name == "interrupted"
