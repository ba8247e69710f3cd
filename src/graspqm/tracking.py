"""MLflow tracking: one store per results tree, one run per experiment, grid points as child runs.

Layout
------
- Tracking URI: ``MLFLOW_TRACKING_URI`` if set, else ``sqlite:///<abs results>/mlflow.db``.
- One MLflow experiment per study name; its artifacts under ``<results>/mlartifacts``.
  :func:`init_store` creates the database and the experiment, once, from one
  workflow rule: parallel first-time creation of a SQLite store races.
- One live parent run per experiment key (dataset, label scheme, feature set,
  classifier, split: :attr:`graspqm.learning.experiments.ExperimentSpec.name`, tag ``graspqm.key``),
  named :func:`run_name` (``classifier · labels · features · split · dataset``), with
  params, metrics, tags, the training dataset (``mlflow.log_input``), artifacts
  (``cv_results.csv``, ``confusion_matrix.csv``/``.png``, and for
  leave-one-object-out ``per_object.csv``) and the fitted model (a logged model,
  MLflow 3 style, named :func:`model_name`; its URI is in the run's tag
  ``graspqm.model_uri``). ``mlflow.source.git.commit`` records the code's commit.
- One child run per grid point (tag ``mlflow.parentRunId``) with that point's
  params and its CV ``mean_test_score``/``std_test_score``/``rank_test_score``.
- A rerun of an experiment supersedes the runs it replaces: their tag
  ``graspqm.superseded`` turns from ``false`` to ``true`` (children included), so
  ``tags.`graspqm.superseded` = 'false'`` shows the live runs only (:data:`LIVE_FILTER`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import subprocess
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import __version__
from .errors import InputError
from .learning.experiments import ExperimentResult, ExperimentSpec

log = logging.getLogger(__name__)

ENV_URI = "MLFLOW_TRACKING_URI"
MODEL_URI_TAG = "graspqm.model_uri"
KEY_TAG = "graspqm.key"
SUPERSEDED_TAG = "graspqm.superseded"
#: MLflow search filter (UI search box, ``mlflow.search_runs``) keeping the live runs.
LIVE_FILTER = f"tags.`{SUPERSEDED_TAG}` = 'false'"
#: Short names of the classifiers and splits in run names.
_SHORT = {"random_forest": "forest", "gradient_boosting": "boosting", "logistic": "logreg",
          "robust_vs_fragile": "rob_vs_frag", "robust_vs_futile": "rob_vs_fut"}


def run_name(spec: ExperimentSpec) -> str:
    """``classifier · labels · features · split · dataset``: what tells runs apart first, as the UI cuts names."""
    parts = (spec.classifier, spec.label_scheme, spec.feature_set, spec.split, spec.dataset)
    return " · ".join(_SHORT.get(x, x) for x in parts)


def model_name(spec: ExperimentSpec) -> str:
    """The logged model's name: its experiment, ``dataset-labels-features-classifier-split``
    (MLflow refuses ``/ : . % " '`` in it)."""
    return "-".join((spec.dataset, spec.label_scheme, spec.feature_set, spec.classifier, spec.split))


def git_commit() -> str | None:
    """The commit of the git work tree this package sits in (None outside one)."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    sha = out.stdout.strip()
    return sha if out.returncode == 0 and len(sha) == 40 else None


def tracking_uri(results_dir: str | os.PathLike) -> str:
    """``$MLFLOW_TRACKING_URI`` if set, else ``sqlite:///<absolute results_dir>/mlflow.db``."""
    env = os.environ.get(ENV_URI)
    if env:
        return env
    return f"sqlite:///{Path(results_dir).resolve() / 'mlflow.db'}"


def _create_sqlite_store(db: Path) -> None:
    """Create a new SQLite store's schema in a scratch file and rename it into place.

    MLflow builds the schema table by table on the first connection; a job killed
    meanwhile (Ctrl-C, a cluster's time limit) left a half-made database whose next
    open fails with "table ... already exists". Renamed only when complete, the store
    is either absent or whole.
    """
    from mlflow.tracking import MlflowClient

    db.parent.mkdir(parents=True, exist_ok=True)
    if db.exists():
        return
    scratch = db.with_name(f".{db.name}.{os.getpid()}.{time.time_ns()}.tmp")  # new name: MLflow caches stores per URI
    scratch.unlink(missing_ok=True)
    try:
        MlflowClient(tracking_uri=f"sqlite:///{scratch}").search_experiments(max_results=1)  # builds the schema
        os.replace(scratch, db)
    finally:
        scratch.unlink(missing_ok=True)


def init_store(uri: str, experiment: str, artifact_root: str | os.PathLike | None = None) -> str:
    """Create the tracking store and the experiment if they do not exist; return the experiment id.

    Idempotent. Call it from one job before any job logs: the first connection
    to a new SQLite store creates its schema, and two jobs doing that at once race.

    Parameters
    ----------
    uri : str
        Tracking URI.
    experiment : str
        Experiment name (the study name).
    artifact_root : path or URI, optional
        Where the experiment's artifacts go (a directory is turned into a file URI).
        Only used when the experiment is created.
    """
    import mlflow
    from mlflow.tracking import MlflowClient

    if uri.startswith("sqlite:///"):
        _create_sqlite_store(Path(uri.removeprefix("sqlite:///")))
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name(experiment)
    if exp is not None:
        if exp.lifecycle_stage == "deleted":
            client.restore_experiment(exp.experiment_id)
        return exp.experiment_id
    location = None
    if artifact_root is not None:
        root = str(artifact_root)
        if "://" not in root:
            Path(root).mkdir(parents=True, exist_ok=True)
            root = Path(root).resolve().as_uri()
        location = root
    try:
        exp_id = client.create_experiment(experiment, artifact_location=location)
    except mlflow.exceptions.MlflowException:
        # Created meanwhile by someone else: fine, use theirs.
        exp = client.get_experiment_by_name(experiment)
        if exp is None:
            raise
        exp_id = exp.experiment_id
    log.info("tracking store %s: experiment %r (%s)", uri, experiment, exp_id)
    return exp_id


def code_version() -> str:
    """``graspqm.__version__``, plus ``+git.<describe>`` when the package sits in a git work tree."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty", "--tags"], cwd=here, capture_output=True,
                             text=True, timeout=5)
        desc = out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        desc = ""
    return f"{__version__}+git.{desc}" if desc else __version__


def config_digest(config: Mapping[str, Any]) -> str:
    """Short SHA-256 of a config (canonical JSON): tells apart runs of two configs."""
    text = json.dumps(config, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclasses.dataclass(frozen=True)
class RunContext:
    """What a run needs to know beyond its experiment.

    Attributes
    ----------
    uri : str
        Tracking URI (see :func:`tracking_uri`).
    experiment : str
        Experiment name; must exist (:func:`init_store`).
    study : str
        Study name (a tag; usually the experiment name).
    hands, objects : sequence of str
        What the dataset was built from.
    config_digest : str
        :func:`config_digest` of the workflow config.
    test_size : float
        Held-out fraction used.
    dataset_source : str
        The dataset file, recorded as the source of the logged training dataset.
    code_version : str, optional
        Defaults to :func:`code_version`.
    tags : dict
        Extra tags for every run.
    """

    uri: str
    experiment: str
    study: str
    hands: Sequence[str]
    objects: Sequence[str]
    config_digest: str = ""
    test_size: float = 0.2
    code_version: str | None = None
    tags: Mapping[str, str] = dataclasses.field(default_factory=dict)
    dataset_source: str = ""


def _pip_requirements() -> list[str]:
    # Pinned from the running environment: MLflow's requirement inference
    # reloads the model in a subprocess, which costs seconds per run.
    import mlflow
    import pandas
    import scipy
    import sklearn

    reqs = [f"mlflow=={mlflow.__version__}", f"scikit-learn=={sklearn.__version__}", f"numpy=={np.__version__}",
            f"scipy=={scipy.__version__}", f"pandas=={pandas.__version__}"]
    try:
        import skops

        reqs.append(f"skops=={skops.__version__}")
    except ImportError:
        pass
    return reqs


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    return v


def _param(v: Any) -> str:
    s = v if isinstance(v, str) else json.dumps(_jsonable(v), sort_keys=True, default=str)
    return s if len(s) <= 6000 else s[:5985] + "...(truncated)"


def run_params(result: ExperimentResult, spec: ExperimentSpec, context: RunContext) -> dict[str, str]:
    """The params of a run, as strings (what :func:`log_experiment` logs)."""
    params = {
        "classifier": spec.classifier, "grid": spec.grid, "best_params": result.best_params,
        "dataset": spec.dataset, "hands": list(context.hands), "objects": list(context.objects),
        "label_scheme": spec.label_scheme, "feature_set": spec.feature_set, "features": list(spec.features),
        "split": spec.split, "seed": result.seed, "cv_folds": result.cv_folds, "test_size": context.test_size,
        "calibrated": result.calibrated is not None, "max_train_rows": spec.max_train_rows,
        "config_digest": context.config_digest, "code_version": context.code_version or code_version(),
    }
    params.update({f"best.{k}": v for k, v in result.best_params.items()})
    return {k: _param(v) for k, v in params.items()}


def run_tags(result: ExperimentResult, spec: ExperimentSpec, context: RunContext) -> dict[str, str]:
    tags = {
        "table": spec.table, "split_kind": result.split_kind, "leaky": str(result.leaky).lower(),
        "dataset": spec.dataset, "study": context.study, "label_scheme": spec.label_scheme,
        "feature_set": spec.feature_set, "classifier": spec.classifier, "config_digest": context.config_digest,
        KEY_TAG: spec.name, SUPERSEDED_TAG: "false",
    }
    commit = git_commit()
    if commit:
        from mlflow.utils.mlflow_tags import MLFLOW_GIT_COMMIT

        tags[MLFLOW_GIT_COMMIT] = commit
    tags.update({str(k): str(v) for k, v in context.tags.items()})
    return tags


def training_dataset(dataset: pd.DataFrame, name: str, source: str = ""):
    """The dataset as an ``mlflow.data`` PandasDataset (digest, schema, profile), for ``mlflow.log_input``."""
    import warnings

    import mlflow.data

    with warnings.catch_warnings():
        # a local path matches MLflow's local-artifact source twice (for "" and "file"); either is the file
        warnings.filterwarnings("ignore", message="The specified dataset source can be interpreted in multiple ways")
        return mlflow.data.from_pandas(dataset, source=source or None, name=name,
                                       targets="category" if "category" in dataset.columns else None)


def supersede(client, exp_id: str, key: str, keep: str) -> int:
    """Tag every live run of experiment key ``key`` but ``keep`` (and their grid-point children)
    ``graspqm.superseded=true``; returns how many parent runs were superseded."""
    old = client.search_runs([exp_id], filter_string=f"tags.`{KEY_TAG}` = '{key}' and {LIVE_FILTER}",
                             max_results=10000)
    parents = [r for r in old if r.info.run_id != keep and "mlflow.parentRunId" not in r.data.tags]
    for r in parents:
        client.set_tag(r.info.run_id, SUPERSEDED_TAG, "true")
        children = client.search_runs([exp_id], filter_string=f"tags.`mlflow.parentRunId` = '{r.info.run_id}'",
                                      max_results=10000)
        for c in children:
            client.set_tag(c.info.run_id, SUPERSEDED_TAG, "true")
    return len(parents)


def _confusion_png(result: ExperimentResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    cm = result.confusion.to_numpy()
    fig = Figure(figsize=(1.4 + 1.1 * len(result.classes), 1.0 + 1.1 * len(result.classes)), dpi=100)
    ax = fig.add_subplot()
    ax.imshow(cm, cmap="Blues")
    ax.set_xticks(range(len(result.classes)), result.classes)
    ax.set_yticks(range(len(result.classes)), result.classes)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    hi = cm.max() if cm.size else 0
    for (i, j), v in np.ndenumerate(cm):
        ax.text(j, i, str(v), ha="center", va="center", color="white" if v > hi / 2 else "black")
    ax.set_title(f"{result.spec.classifier} ({result.split_kind})\ntest acc {result.test_accuracy:.2f}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)


def _experiment_id(client, context: RunContext) -> str:
    exp = client.get_experiment_by_name(context.experiment)
    if exp is None:
        raise InputError(context.uri, f"experiment {context.experiment!r} does not exist: run init_store first "
                         "(the workflow's init_tracking rule)", key="experiment")
    return exp.experiment_id


def _log_grid_points(client, exp_id: str, parent_id: str, result: ExperimentResult, tags: Mapping[str, str]) -> None:
    from mlflow.entities import Metric, Param, RunTag
    from mlflow.utils.mlflow_tags import MLFLOW_PARENT_RUN_ID, MLFLOW_RUN_NAME

    now = int(time.time() * 1000)
    for i, row in result.cv_results.reset_index(drop=True).iterrows():
        name = f"{result.spec.classifier}[{i}]"
        run = client.create_run(exp_id, run_name=name, tags={**tags, MLFLOW_PARENT_RUN_ID: parent_id,
                                                             "grid_point": str(i)})
        params = [Param(str(k), _param(v)) for k, v in row["params"].items()]
        metrics = [Metric(k, float(row[k]), now, 0) for k in ("mean_test_score", "std_test_score", "rank_test_score",
                                                              "mean_fit_time") if k in row]
        client.log_batch(run.info.run_id, metrics=metrics, params=params,
                         tags=[RunTag(MLFLOW_RUN_NAME, name)])
        client.set_terminated(run.info.run_id)


def log_experiment(result: ExperimentResult, spec: ExperimentSpec | None, context: RunContext,
                   dataset=None) -> str:
    """Log one experiment as an MLflow run (plus one child run per grid point); return the run id.

    The experiment key's earlier live runs are superseded (:func:`supersede`) once this
    one is complete.

    Parameters
    ----------
    result : ExperimentResult
    spec : ExperimentSpec, optional
        Defaults to ``result.spec``.
    context : RunContext
    dataset : mlflow.data.Dataset, optional
        The training dataset to log (:func:`training_dataset`); none logged without it.

    Returns
    -------
    str
        The parent run id. Its tag ``graspqm.model_uri`` holds the logged model's URI.
    """
    import mlflow
    import mlflow.sklearn
    from mlflow.models import infer_signature
    from mlflow.tracking import MlflowClient

    spec = spec or result.spec
    mlflow.set_tracking_uri(context.uri)
    client = MlflowClient(tracking_uri=context.uri)
    exp_id = _experiment_id(client, context)
    tags = run_tags(result, spec, context)
    with mlflow.start_run(experiment_id=exp_id, run_name=run_name(spec), tags=tags) as run:
        run_id = run.info.run_id
        if dataset is not None:
            mlflow.log_input(dataset, context="training")
        mlflow.log_params(run_params(result, spec, context))
        mlflow.log_metrics(result.metrics())
        with tempfile.TemporaryDirectory(prefix="graspqm-mlflow-") as tmp:
            tmp = Path(tmp)
            result.cv_results.assign(params=result.cv_results["params"].map(_param)).to_csv(
                tmp / "cv_results.csv", index=False)
            result.confusion.to_csv(tmp / "confusion_matrix.csv")
            _confusion_png(result, tmp / "confusion_matrix.png")
            if result.per_group is not None:
                result.per_group.to_csv(tmp / "per_object.csv", index=False)
            mlflow.log_artifacts(str(tmp))
        model = result.model
        example = result.input_example
        signature = infer_signature(example, model.predict(example))
        info = mlflow.sklearn.log_model(
            model, name=model_name(spec), signature=signature, input_example=example,
            pip_requirements=_pip_requirements(), skops_trusted_types=_trusted_types(model),
            params={"dataset": spec.dataset, "label_scheme": spec.label_scheme, "classifier": spec.classifier},
            tags={"hands": ",".join(context.hands), "features": ",".join(spec.features)},
            # read back by graspqm.predict: which hands and features the model expects
            metadata={"graspqm_hands": list(context.hands), "graspqm_features": list(spec.features),
                      "graspqm_label_scheme": spec.label_scheme, "graspqm_classes": list(result.classes)},
        )
        mlflow.set_tag(MODEL_URI_TAG, info.model_uri)
        _log_grid_points(client, exp_id, run_id, result, tags)
    n_old = supersede(client, exp_id, spec.name, keep=run_id)
    log.info("logged %s as run %s (model %s)%s", spec.name, run_id, info.model_uri,
             f"; {n_old} earlier run(s) superseded" if n_old else "")
    return run_id


def _trusted_types(model) -> list[str] | None:
    # MLflow 3 saves sklearn models with skops, which refuses types outside its
    # default allow-list (e.g. the calibration wrappers). We built this model
    # ourselves, so its own types are trusted; loading stays guarded by the list.
    try:
        import skops.io
    except ImportError:
        return None
    return skops.io.get_untrusted_types(data=skops.io.dumps(model)) or None


def load_model(uri_or_path: str | os.PathLike, tracking_uri: str | None = None) -> Any:
    """Load a logged scikit-learn model from an MLflow URI or a local model directory.

    Parameters
    ----------
    uri_or_path : str or path
        ``models:/<model id>``, ``runs:/<run id>/<model name>``, a file URI, or a local
        directory holding an ``MLmodel`` file.
    tracking_uri : str, optional
        Needed to resolve ``models:/`` and ``runs:/`` URIs unless
        ``MLFLOW_TRACKING_URI`` is set.

    Raises
    ------
    InputError
        When a local path is not an MLflow model directory.
    """
    import mlflow
    import mlflow.sklearn

    text = str(uri_or_path)
    if "://" not in text and ":/" not in text:
        path = Path(text)
        if not (path / "MLmodel").is_file():
            raise InputError(path, "not an MLflow model directory (no MLmodel file)", key="model")
        return mlflow.sklearn.load_model(str(path.resolve()))
    if tracking_uri:
        mlflow.set_tracking_uri(tracking_uri)
    return mlflow.sklearn.load_model(text)


def logged_model_uri(uri: str, run_id: str) -> str:
    """The URI of the model logged by the run ``run_id`` (its tag ``graspqm.model_uri``; "" if none)."""
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=uri).get_run(run_id).data.tags.get(MODEL_URI_TAG, "")
