"""The model-selection study's vocabulary: label schemes, classifiers and their default grids, feature
sets, one experiment (:class:`ExperimentSpec`) and what it measured (:class:`ExperimentResult`), and the
study's list of experiments (:func:`study_specs`); running them is :mod:`graspqm.learning.models`.

No scikit-learn here: the workflow reads these when it parses (every Snakemake start, and on a
cluster every job), and importing scikit-learn costs about a second.

Label schemes (``ExperimentSpec.label_scheme``):

- ``"binary"``: stable/unstable, per execution (Table II).
- ``"category3"``: robust/fragile/futile, per cluster (Tables I and II).
- ``"robust_vs_fragile"``: only executions of robust and fragile clusters (Table I's
  2-class column header in the paper).
- ``"robust_vs_futile"``: only robust and futile clusters (Table I's caption).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..errors import InputError
from ..labels import EXTRA_FEATURES, SEVEN, SEVEN_NORM

#: Classes of each label scheme, in the order used for confusion matrices.
LABEL_SCHEMES: dict[str, tuple[str, ...]] = {
    "binary": ("stable", "unstable"),
    "category3": ("robust", "fragile", "futile"),
    "robust_vs_fragile": ("robust", "fragile"),
    "robust_vs_futile": ("robust", "futile"),
}
#: The label column each scheme reads.
SCHEME_COLUMN = {"binary": "binary", "category3": "category", "robust_vs_fragile": "category",
                 "robust_vs_futile": "category"}
#: Class whose probability is the success probability (binary scheme).
POSITIVE = "stable"
SPLITS = ("grouped", "random", "logo")
PAPER_CLASSIFIERS = ("knn", "tree")
CLASSIFIERS = ("knn", "tree", "random_forest", "gradient_boosting", "svm", "logistic", "mlp")

#: Small default grids (the config supplies the real ones); keys are the
#: classifier's own parameter names, without the ``clf__`` pipeline prefix.
DEFAULT_GRIDS: dict[str, dict[str, list]] = {
    "knn": {"n_neighbors": [5, 15, 45], "weights": ["uniform", "distance"]},
    "tree": {"max_depth": [3, 5, 8, None], "min_samples_leaf": [1, 20]},
    "random_forest": {"max_depth": [8, None], "min_samples_leaf": [5]},
    "gradient_boosting": {"learning_rate": [0.1], "max_leaf_nodes": [15, 31]},
    "svm": {"C": [1.0, 10.0], "gamma": ["scale"]},
    "logistic": {"C": [0.1, 1.0, 10.0]},
    "mlp": {"alpha": [1e-4, 1e-2]},
}


#: Default training-row caps (seeded stratified subsample) for the classifiers whose
#: cost grows fastest with the rows; ``study_specs(max_train_rows=...)`` overrides.
DEFAULT_MAX_TRAIN_ROWS: dict[str, int] = {"svm": 4000, "mlp": 6000}


def features_of(feature_set: str) -> tuple[str, ...]:
    """Feature columns of a feature set.

    ``"seven"``: the paper's seven normalised metrics; ``"extended"``: those plus
    ``epsilon_norm, force_closure, n_contacts`` and the grasp family one-hot (``family_power``,
    ``family_precision``, ``family_antipodal``); a metric name such as ``"Q_A1"``:
    that metric alone (Table I).
    """
    if feature_set == "seven":
        return SEVEN_NORM
    if feature_set == "extended":
        return (*SEVEN_NORM, *EXTRA_FEATURES)
    if feature_set in SEVEN:
        return (f"{feature_set}_norm",)
    raise InputError(None, f"unknown feature set {feature_set!r}; expected 'seven', 'extended' or one of "
                     f"{list(SEVEN)}", key="feature_set")


@dataclasses.dataclass(frozen=True)
class ExperimentSpec:
    """One experiment: a dataset, a label scheme, a feature set, a classifier and its grid, a split.

    Attributes
    ----------
    table : str
        ``"table1"``, ``"table2"`` or ``"beyond"`` (where the result is reported).
    dataset : str
        Dataset name (``results/datasets/{dataset}.parquet``).
    label_scheme : str
        A key of :data:`LABEL_SCHEMES`.
    feature_set : str
        See :func:`features_of`.
    classifier : str
        One of :data:`CLASSIFIERS`.
    grid : dict
        Plain parameter grid (classifier parameter -> list of values).
    split : str
        ``"grouped"``, ``"random"`` (leaky, the paper's) or ``"logo"``.
    calibrate : bool
        Fit a sigmoid-calibrated success probability (binary scheme only).
    max_train_rows : int or None
        Subsample the training rows to this many (seeded) before the grid
        search; for classifiers whose cost grows faster than linearly (SVM).
    """

    table: str
    dataset: str
    label_scheme: str
    feature_set: str
    classifier: str
    grid: Mapping[str, Sequence] = dataclasses.field(default_factory=dict)
    split: str = "grouped"
    calibrate: bool = False
    max_train_rows: int | None = None

    def __post_init__(self):
        if self.label_scheme not in LABEL_SCHEMES:
            raise InputError(None, f"unknown label scheme {self.label_scheme!r}; expected one of "
                             f"{list(LABEL_SCHEMES)}", key="label_scheme")
        if self.split not in SPLITS:
            raise InputError(None, f"unknown split {self.split!r}; expected one of {list(SPLITS)}", key="split")
        if self.classifier not in CLASSIFIERS:
            raise InputError(None, f"unknown classifier {self.classifier!r}; expected one of {list(CLASSIFIERS)}",
                             key="classifier")
        features_of(self.feature_set)
        # A plain dict of lists, so that specs compare, hash by name and serialise.
        object.__setattr__(self, "grid", {k: list(v) if isinstance(v, (list, tuple)) else [v]
                                          for k, v in dict(self.grid).items()})

    def __hash__(self) -> int:
        # The grid is a dict (unhashable); the name identifies a spec within a study.
        return hash((self.table, self.name))

    @property
    def features(self) -> tuple[str, ...]:
        return features_of(self.feature_set)

    @property
    def job(self) -> tuple[str, str, str]:
        """(dataset, label scheme, feature set): the unit of one workflow job.

        The single-metric experiments of Table I share one job per (dataset, scheme),
        ``single_metrics``: each is a second or two, so a job each would spend most of
        its time starting up."""
        features = "single_metrics" if self.feature_set in SEVEN else self.feature_set
        return (self.dataset, self.label_scheme, features)

    @property
    def name(self) -> str:
        """Run name, e.g. ``barrett/category3/Q_A1/knn/grouped``."""
        return "/".join((self.dataset, self.label_scheme, self.feature_set, self.classifier, self.split))

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping) -> "ExperimentSpec":
        return cls(**dict(d))


@dataclasses.dataclass
class ExperimentResult:
    """What one experiment measured, and the fitted model.

    ``cv_mean``/``cv_std``: the best grid point's CV accuracy over the training part
    (for ``logo``: of the grid search over all rows). ``test_accuracy``,
    ``balanced_accuracy``, ``macro_f1``, ``confusion``: on the held-out test part (for
    ``logo``: pooled over the held-out objects). ``baseline_accuracy``: the majority
    class of the training part predicted for every test row. ``brier``: Brier score of
    the calibrated success probability on the test part (binary scheme with
    calibration; NaN otherwise).
    """

    spec: ExperimentSpec
    split_kind: str
    leaky: bool
    classes: tuple[str, ...]
    cv_mean: float
    cv_std: float
    test_accuracy: float
    balanced_accuracy: float
    macro_f1: float
    baseline_accuracy: float
    best_params: dict
    cv_results: pd.DataFrame
    confusion: pd.DataFrame
    estimator: Any
    n_train: int
    n_test: int
    n_train_groups: int
    n_test_groups: int
    cv_folds: int
    seed: int
    calibrated: Any = None
    brier: float = float("nan")
    brier_uncalibrated: float = float("nan")
    per_group: pd.DataFrame | None = None
    input_example: pd.DataFrame | None = None
    fit_seconds: float = float("nan")

    @property
    def model(self) -> Any:
        """The model to deploy: the calibrated one when there is one, else the tuned pipeline."""
        return self.calibrated if self.calibrated is not None else self.estimator

    def metrics(self) -> dict[str, float]:
        """Scalar metrics, NaN-free (brier only where it was computed)."""
        out = {
            "cv_mean": self.cv_mean, "cv_std": self.cv_std, "test_accuracy": self.test_accuracy,
            "balanced_accuracy": self.balanced_accuracy, "macro_f1": self.macro_f1,
            "baseline_accuracy": self.baseline_accuracy, "n_train": float(self.n_train),
            "n_test": float(self.n_test), "fit_seconds": self.fit_seconds,
        }
        if np.isfinite(self.brier):
            out["brier"] = self.brier
        if np.isfinite(self.brier_uncalibrated):
            out["brier_uncalibrated"] = self.brier_uncalibrated
        return {k: float(v) for k, v in out.items() if np.isfinite(v)}

    def summary(self) -> dict[str, Any]:
        """One flat row for the results table (spec fields, metrics, best params as text)."""
        row = {k: v for k, v in self.spec.to_dict().items() if k != "grid"}
        row.update(split_kind=self.split_kind, leaky=self.leaky, n_train_groups=self.n_train_groups,
                   n_test_groups=self.n_test_groups, cv_folds=self.cv_folds, seed=self.seed)
        row.update(cv_mean=self.cv_mean, cv_std=self.cv_std, test_accuracy=self.test_accuracy,
                   balanced_accuracy=self.balanced_accuracy, macro_f1=self.macro_f1,
                   baseline_accuracy=self.baseline_accuracy, brier=self.brier,
                   brier_uncalibrated=self.brier_uncalibrated, n_train=self.n_train, n_test=self.n_test,
                   fit_seconds=self.fit_seconds, best_params=repr(self.best_params))
        return row


# --------------------------------------------------------------------------- the study


def study_specs(
    *,
    table1_dataset: str,
    table2_dataset: str,
    beyond_datasets: Sequence[str] = (),
    grids: Mapping[str, Mapping[str, Sequence]] | None = None,
    paper_splits: Sequence[str] = ("grouped", "random"),
    table1_schemes: Sequence[str] = ("category3", "robust_vs_fragile", "robust_vs_futile"),
    table2_schemes: Sequence[str] = ("binary", "category3"),
    beyond_classifiers: Sequence[str] = CLASSIFIERS,
    beyond_feature_sets: Sequence[str] = ("seven", "extended"),
    beyond_schemes: Sequence[str] = ("binary", "category3"),
    logo_classifiers: Sequence[str] = ("tree", "logistic"),
    logo_datasets: Sequence[str] | None = None,
    max_train_rows: Mapping[str, int] | None = None,
) -> list[ExperimentSpec]:
    """Every experiment of the study, the paper's and beyond, without duplicates.

    Table I: each of the seven metrics alone, ``table1_dataset``, ``table1_schemes``,
    the paper's two classifiers, each split in ``paper_splits``. Table II: the seven
    together on ``table2_dataset``, the paper's two classifiers, ``table2_schemes``,
    each split in ``paper_splits``. Beyond: every ``beyond_classifiers`` x
    ``beyond_feature_sets`` x ``beyond_schemes`` on every ``beyond_datasets`` (grouped
    split), plus leave-one-object-out for ``logo_classifiers`` on the seven metrics.
    The binary scheme always gets a calibrated success probability.

    Parameters
    ----------
    grids : dict, optional
        Classifier -> plain grid; missing classifiers use :data:`DEFAULT_GRIDS`.
    max_train_rows : dict, optional
        Classifier -> training-row cap; default :data:`DEFAULT_MAX_TRAIN_ROWS`,
        ``{}`` for none.
    """
    grids = {**DEFAULT_GRIDS, **(grids or {})}
    caps = dict(DEFAULT_MAX_TRAIN_ROWS if max_train_rows is None else max_train_rows)
    logo_datasets = list(beyond_datasets if logo_datasets is None else logo_datasets)
    specs: dict[tuple, ExperimentSpec] = {}

    def add(table, dataset, scheme, fset, clf, split):
        spec = ExperimentSpec(table=table, dataset=dataset, label_scheme=scheme, feature_set=fset, classifier=clf,
                              grid=grids[clf], split=split, calibrate=scheme == "binary",
                              max_train_rows=caps.get(clf))
        specs.setdefault((dataset, scheme, fset, clf, split), spec)

    for split in paper_splits:
        for scheme in table1_schemes:
            for metric in SEVEN:
                for clf in PAPER_CLASSIFIERS:
                    add("table1", table1_dataset, scheme, metric, clf, split)
        for scheme in table2_schemes:
            for clf in PAPER_CLASSIFIERS:
                add("table2", table2_dataset, scheme, "seven", clf, split)
    for dataset in beyond_datasets:
        for scheme in beyond_schemes:
            for fset in beyond_feature_sets:
                for clf in beyond_classifiers:
                    add("beyond", dataset, scheme, fset, clf, "grouped")
    for dataset in logo_datasets:
        for scheme in beyond_schemes:
            for clf in logo_classifiers:
                add("beyond", dataset, scheme, "seven", clf, "logo")
    return list(specs.values())


def group_specs(specs: Sequence[ExperimentSpec]) -> dict[tuple[str, str, str], list[ExperimentSpec]]:
    """Specs by workflow job: (dataset, label scheme, feature set) -> specs, in order."""
    out: dict[tuple[str, str, str], list[ExperimentSpec]] = {}
    for s in specs:
        out.setdefault(s.job, []).append(s)
    return out


def results_frame(results: Sequence[ExperimentResult]) -> pd.DataFrame:
    """One row per result (:meth:`ExperimentResult.summary`): the input of :mod:`graspqm.tables`."""
    return pd.DataFrame([r.summary() for r in results])
