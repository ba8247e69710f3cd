"""Model selection: label schemes, classifiers, grid search, evaluation (splits and folds: :mod:`graspqm.learning.splits`).

Every experiment is a scikit-learn :class:`~sklearn.pipeline.Pipeline` (scaling
inside, so no statistic of the test rows reaches training) tuned by
:class:`~sklearn.model_selection.GridSearchCV` on accuracy, the paper's score.

Splits (``ExperimentSpec.split``):

- ``"grouped"`` (the honest default): the held-out test part and every CV fold
  keep all executions of one candidate (``grasp_id``) on one side, stratified by
  the label as far as grouping allows (:class:`StratifiedGroupKFold`).
- ``"random"``: the paper's setting, rows split at random (stratified), CV folds
  likewise. Executions of one candidate share their features, so this leaks: it
  is run to show by how much it inflates accuracy, and labelled as leaky.
- ``"logo"``: leave-one-object-out. For each object, a grid search (grouped CV by
  ``grasp_id``) on the other objects and a test on the held-out one; predictions
  pooled. The model logged is the grid search over all rows.

The experiments, their label schemes and results are :mod:`graspqm.learning.experiments`.
"""

from __future__ import annotations

import logging
import time
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from sklearn.base import clone
from sklearn.calibration import CalibratedClassifierCV
from sklearn.dummy import DummyClassifier
from sklearn.ensemble import HistGradientBoostingClassifier, RandomForestClassifier
from sklearn.exceptions import ConvergenceWarning
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import (
    accuracy_score,
    balanced_accuracy_score,
    brier_score_loss,
    confusion_matrix,
    f1_score,
)
from sklearn.model_selection import GridSearchCV, LeaveOneGroupOut, train_test_split
from sklearn.neighbors import KNeighborsClassifier
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.tree import DecisionTreeClassifier
from threadpoolctl import threadpool_limits

from ..errors import InputError
from .experiments import (CLASSIFIERS, LABEL_SCHEMES, POSITIVE, SCHEME_COLUMN, ExperimentResult,
                          ExperimentSpec)
from .splits import grouped_folds, grouped_split, random_folds, random_split

log = logging.getLogger(__name__)


class InsufficientData(InputError):
    """The dataset is too small for an experiment (too few candidates of a class): it is skipped."""

def make_estimator(classifier: str, seed: int) -> Any:
    """A fresh, seeded, un-tuned estimator for ``classifier`` (one of :data:`CLASSIFIERS`)."""
    seed = int(seed) % (2**32)
    if classifier == "knn":
        return KNeighborsClassifier()
    if classifier == "tree":
        return DecisionTreeClassifier(random_state=seed)
    if classifier == "random_forest":
        # 50 trees on half-size bootstrap samples, one core: the workflow
        # parallelises jobs, not trees, and the study's time budget is minutes.
        return RandomForestClassifier(n_estimators=50, max_samples=0.5, random_state=seed, n_jobs=1)
    if classifier == "gradient_boosting":
        return HistGradientBoostingClassifier(max_iter=200, early_stopping=True, random_state=seed)
    if classifier == "svm":
        # No internal Platt CV (deprecated in sklearn 1.9): success probabilities come
        # from CalibratedClassifierCV on grouped folds instead.
        return SVC(kernel="rbf", random_state=seed)
    if classifier == "logistic":
        return LogisticRegression(max_iter=1000)
    if classifier == "mlp":
        return MLPClassifier(hidden_layer_sizes=(32,), max_iter=200, early_stopping=True, random_state=seed)
    raise InputError(None, f"unknown classifier {classifier!r}; expected one of {list(CLASSIFIERS)}",
                     key="classifier")


def make_pipeline(classifier: str, seed: int) -> Pipeline:
    """``StandardScaler`` then the classifier, as one Pipeline (scaling fitted on training folds only)."""
    return Pipeline([("scale", StandardScaler()), ("clf", make_estimator(classifier, seed))])


def pipeline_grid(grid: Mapping[str, Sequence]) -> dict[str, list]:
    """Prefix a plain grid's keys with ``clf__`` (keys already naming a step are kept)."""
    out = {}
    for k, v in grid.items():
        values = list(v) if isinstance(v, (list, tuple)) else [v]
        out[k if "__" in k else f"clf__{k}"] = values
    return out


# --------------------------------------------------------------------------- labels


def select_labels(df: pd.DataFrame, scheme: str) -> tuple[pd.DataFrame, np.ndarray]:
    """Rows and labels of a label scheme.

    Returns
    -------
    rows : DataFrame
        ``df`` restricted to the scheme's classes (index reset).
    y : (n,) object
        The labels.
    """
    if scheme not in LABEL_SCHEMES:
        raise InputError(None, f"unknown label scheme {scheme!r}", key="label_scheme")
    col = SCHEME_COLUMN[scheme]
    if col not in df.columns:
        raise InputError("dataset", f"missing label column {col!r}", key=col)
    rows = df[df[col].isin(LABEL_SCHEMES[scheme])].reset_index(drop=True)
    return rows, rows[col].to_numpy(dtype=object)


# --------------------------------------------------------------------------- experiments


def _subsample(n: int, max_rows: int | None, y: np.ndarray, seed: int) -> np.ndarray:
    if max_rows is None or n <= max_rows:
        return np.arange(n)
    idx, _ = train_test_split(np.arange(n), train_size=max_rows, random_state=int(seed) % (2**32),
                              stratify=y if np.unique(y, return_counts=True)[1].min() >= 2 else None)
    return np.sort(idx)


def _search(spec: ExperimentSpec, X: pd.DataFrame, y: np.ndarray, folds, seed: int) -> GridSearchCV:
    # A grid point that cannot be fitted on this data (k-NN with more neighbours than training
    # rows, say) scores NaN and is counted in the log, rather than failing the whole job.
    search = GridSearchCV(make_pipeline(spec.classifier, seed), pipeline_grid(spec.grid), scoring="accuracy",
                          cv=folds, n_jobs=1, refit=True, error_score=np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        warnings.simplefilter("ignore", UserWarning)  # sklearn's FitFailedWarning; counted below
        search.fit(X, y)
    failed = int(np.isnan(search.cv_results_["mean_test_score"]).sum())
    if failed:
        log.warning("%s: %d of %d grid points could not be fitted on %d rows (scored NaN)", spec.name, failed,
                    len(search.cv_results_["params"]), len(y))
    return search


def _cv_table(search: GridSearchCV) -> pd.DataFrame:
    cv = pd.DataFrame(search.cv_results_)
    keep = [c for c in cv.columns if c.startswith("param_") or c.startswith("split") or c in (
        "params", "mean_test_score", "std_test_score", "rank_test_score", "mean_fit_time", "mean_score_time")]
    cv = cv[keep].copy()
    cv["params"] = cv["params"].map(lambda p: {k.removeprefix("clf__"): v for k, v in p.items()})
    cv.columns = [c.replace("param_clf__", "param_") for c in cv.columns]
    return cv


def _best_params(search: GridSearchCV) -> dict:
    return {k.removeprefix("clf__"): _plain(v) for k, v in search.best_params_.items()}


def _plain(v):
    return v.item() if isinstance(v, np.generic) else v


def _scores(y_true, y_pred, y_base, classes) -> dict:
    return dict(
        test_accuracy=float(accuracy_score(y_true, y_pred)),
        balanced_accuracy=float(balanced_accuracy_score(y_true, y_pred)),
        macro_f1=float(f1_score(y_true, y_pred, labels=list(classes), average="macro", zero_division=0)),
        baseline_accuracy=float(accuracy_score(y_true, y_base)),
        confusion=pd.DataFrame(confusion_matrix(y_true, y_pred, labels=list(classes)),
                               index=pd.Index(classes, name="true"), columns=pd.Index(classes, name="predicted")),
    )


def _majority(y_train) -> Any:
    return DummyClassifier(strategy="most_frequent").fit(np.zeros((len(y_train), 1)), y_train)


def _p_positive(model, X) -> np.ndarray:
    col = list(model.classes_).index(POSITIVE)
    return model.predict_proba(X)[:, col]


def run_experiment(df: pd.DataFrame, spec: ExperimentSpec, seed: int, cv_folds: int = 5,
                   test_size: float = 0.2, n_threads: int = 1, logo_inner_folds: int = 3,
                   calibration_folds: int = 3) -> ExperimentResult:
    """Grid-search one classifier on one dataset and label scheme; evaluate on held-out data.

    Parameters
    ----------
    df : DataFrame
        A dataset (:func:`graspqm.labels.build_dataset`): ids, features, labels.
    spec : ExperimentSpec
    seed : int
        Config seed: splits, folds, subsampling and the estimators derive from it.
    cv_folds : int
        Folds of the CV inside the training part (grouped unless ``split="random"``).
    test_size : float
        Fraction held out (``grouped``/``random``).
    n_threads : int
        Cap on OpenMP/BLAS threads during the fits (1: the workflow parallelises jobs).
    logo_inner_folds : int
        Folds of the grid search inside each leave-one-object-out training part
        (one search per object: fewer folds keep it affordable). The final
        search over all objects uses ``cv_folds``.
    calibration_folds : int
        Folds (grouped where the split is) for the sigmoid calibration of the
        binary success probability.

    Returns
    -------
    ExperimentResult
    """
    t0 = time.perf_counter()
    missing = [c for c in (*spec.features, "grasp_id", "object") if c not in df.columns]
    if missing:
        raise InputError(spec.dataset, f"dataset lacks column(s) {missing}", key="columns")
    rows, y = select_labels(df, spec.label_scheme)
    classes = tuple(c for c in LABEL_SCHEMES[spec.label_scheme] if c in set(y))
    if len(classes) < 2:
        raise InputError(spec.dataset, f"label scheme {spec.label_scheme!r} has {len(classes)} class(es) "
                         f"{list(classes)} in this dataset; need 2 or more", key=SCHEME_COLUMN[spec.label_scheme])
    # Every class needs enough candidates (clusters) to appear in the held-out part and in
    # every training fold; with fewer the experiment is skipped (and counted), not faked.
    need = cv_folds + 1
    per_class = pd.Series(rows["grasp_id"].to_numpy()).groupby(y).nunique()
    short = {str(c): int(per_class.get(c, 0)) for c in classes if per_class.get(c, 0) < need}
    if short:
        raise InsufficientData(spec.dataset, f"{spec.name}: too few candidates per class {short} for a held-out "
                               f"split and {cv_folds}-fold CV (need {need} each)", key=spec.label_scheme)
    X = rows[list(spec.features)].astype(np.float64)
    bad = ~np.isfinite(X.to_numpy()).all(axis=1)
    if bad.any():
        raise InputError(spec.dataset, f"{int(bad.sum())} row(s) with non-finite features, e.g. grasp "
                         f"{rows.loc[bad, 'grasp_id'].iloc[0]!r}", key=",".join(spec.features))
    groups = rows["grasp_id"].to_numpy()
    # One thread per job: the workflow runs jobs in parallel, and OpenMP/BLAS
    # threads fighting over 2 cores made HistGradientBoosting 10x slower.
    with threadpool_limits(limits=n_threads):
        if spec.split == "logo":
            result = _run_logo(spec, rows, X, y, groups, classes, seed, cv_folds, logo_inner_folds)
        else:
            result = _run_holdout(spec, rows, X, y, groups, classes, seed, cv_folds, test_size, calibration_folds)
    result.fit_seconds = time.perf_counter() - t0
    log.info("%s: cv %.3f +- %.3f, test %.3f (baseline %.3f), %.1f s", spec.name, result.cv_mean, result.cv_std,
             result.test_accuracy, result.baseline_accuracy, result.fit_seconds)
    return result


def _run_holdout(spec, rows, X, y, groups, classes, seed, cv_folds, test_size, calibration_folds) -> ExperimentResult:
    if spec.split == "grouped":
        tr, te = grouped_split(rows, y, test_size, seed)
    else:
        tr, te = random_split(rows, y, test_size, seed)
    sub = tr[_subsample(len(tr), spec.max_train_rows, y[tr], seed)]
    Xtr, ytr, gtr = X.iloc[sub], y[sub], groups[sub]
    def folds_of(k):
        return grouped_folds(ytr, gtr, k, seed) if spec.split == "grouped" else random_folds(ytr, k, seed)

    folds = folds_of(cv_folds)
    search = _search(spec, Xtr, ytr, folds, seed)
    best = search.best_estimator_
    Xte, yte = X.iloc[te], y[te]
    scores = _scores(yte, best.predict(Xte), _majority(ytr).predict(np.zeros((len(te), 1))), classes)
    result = ExperimentResult(
        spec=spec, split_kind=spec.split, leaky=spec.split == "random", classes=classes,
        cv_mean=float(search.best_score_), cv_std=float(search.cv_results_["std_test_score"][search.best_index_]),
        best_params=_best_params(search), cv_results=_cv_table(search), estimator=best,
        n_train=len(sub), n_test=len(te), n_train_groups=len(pd.unique(gtr)), n_test_groups=len(pd.unique(groups[te])),
        cv_folds=cv_folds, seed=int(seed), input_example=Xtr.head(5).reset_index(drop=True), **scores)
    if spec.label_scheme == "binary" and spec.calibrate:
        cal_folds = folds if calibration_folds == cv_folds else folds_of(calibration_folds)
        _calibrate(result, best, Xtr, ytr, cal_folds, Xte, yte)
    return result


def _calibrate(result: ExperimentResult, best, Xtr, ytr, folds, Xte, yte) -> None:
    # Sigmoid on out-of-fold scores of the tuned pipeline (folds grouped where
    # the split is), then one refit on all training rows.
    cal = CalibratedClassifierCV(clone(best), method="sigmoid", cv=folds, ensemble=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        cal.fit(Xtr, ytr)
    truth = (np.asarray(yte) == POSITIVE).astype(float)
    result.calibrated = cal
    result.brier = float(brier_score_loss(truth, _p_positive(cal, Xte)))
    if hasattr(best, "predict_proba"):
        result.brier_uncalibrated = float(brier_score_loss(truth, _p_positive(best, Xte)))


def _run_logo(spec, rows, X, y, groups, classes, seed, cv_folds, inner_folds) -> ExperimentResult:
    objects = rows["object"].to_numpy()
    if len(pd.unique(objects)) < 2:
        raise InsufficientData(spec.dataset, "leave-one-object-out needs at least 2 objects", key="object")
    pred = np.empty(len(y), dtype=object)
    base = np.empty(len(y), dtype=object)
    per = []
    for tr, te in LeaveOneGroupOut().split(X, y, objects):
        sub = tr[_subsample(len(tr), spec.max_train_rows, y[tr], seed)]
        search = _search(spec, X.iloc[sub], y[sub], grouped_folds(y[sub], groups[sub], inner_folds, seed), seed)
        pred[te] = search.best_estimator_.predict(X.iloc[te])
        base[te] = _majority(y[sub]).predict(np.zeros((len(te), 1)))
        per.append(dict(object=objects[te[0]], n_test=len(te), test_accuracy=accuracy_score(y[te], pred[te]),
                        baseline_accuracy=accuracy_score(y[te], base[te]), best_params=repr(_best_params(search))))
    scores = _scores(y, pred, base, classes)
    # The model to log: the same search over every object.
    sub = _subsample(len(y), spec.max_train_rows, y, seed)
    final = _search(spec, X.iloc[sub], y[sub], grouped_folds(y[sub], groups[sub], cv_folds, seed), seed)
    return ExperimentResult(
        spec=spec, split_kind="logo", leaky=False, classes=classes, cv_mean=float(final.best_score_),
        cv_std=float(final.cv_results_["std_test_score"][final.best_index_]), best_params=_best_params(final),
        cv_results=_cv_table(final), estimator=final.best_estimator_, n_train=len(sub), n_test=len(y),
        n_train_groups=len(pd.unique(groups[sub])), n_test_groups=len(pd.unique(groups)), cv_folds=cv_folds,
        seed=int(seed), per_group=pd.DataFrame(per), input_example=X.iloc[sub].head(5).reset_index(drop=True),
        **scores)
