"""Train/test splits and CV folds of a dataset: grouped by candidate (``grasp_id``), or at random.

Every execution of one candidate shares its features, so only the grouped splits keep the
test rows unseen; the random ones are the paper's setting, run to show how much they leak
(:mod:`graspqm.learning.models`, "Splits").
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
from sklearn.model_selection import StratifiedGroupKFold, StratifiedKFold, train_test_split

from ..errors import InputError


def _labels(df: pd.DataFrame, label) -> np.ndarray:
    return df[label].to_numpy() if isinstance(label, str) else np.asarray(label)


def grouped_folds(y: np.ndarray, groups: np.ndarray, n_splits: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Stratified, grouped CV folds: every group on one side of each fold.

    Parameters
    ----------
    y : (n,) labels
    groups : (n,) group ids (``grasp_id``)
    n_splits : int
    seed : int

    Returns
    -------
    list of (train_idx, test_idx), positional int arrays.
    """
    n_groups = len(pd.unique(groups))
    if n_groups < n_splits:
        raise InputError("dataset", f"{n_groups} candidate(s), fewer than the {n_splits} folds asked for",
                         key="grasp_id")
    cv = StratifiedGroupKFold(n_splits=n_splits, shuffle=True, random_state=int(seed) % (2**32))
    with warnings.catch_warnings():
        # A class rarer than n_splits groups cannot be stratified: sklearn warns, we accept.
        warnings.simplefilter("ignore", UserWarning)
        return [(tr, te) for tr, te in cv.split(np.zeros(len(y)), y, groups)]


def random_folds(y: np.ndarray, n_splits: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Stratified, ungrouped CV folds (the paper's setting; leaky on this data)."""
    cv = StratifiedKFold(n_splits=n_splits, shuffle=True, random_state=int(seed) % (2**32))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return list(cv.split(np.zeros(len(y)), y))


def grouped_split(df: pd.DataFrame, label, test_size: float = 0.2, seed: int = 0,
                  group: str = "grasp_id") -> tuple[np.ndarray, np.ndarray]:
    """Held-out test split that keeps every candidate's executions on one side.

    One fold of a :class:`StratifiedGroupKFold` with ``round(1/test_size)`` folds:
    the fold whose size is nearest to ``test_size``.

    Parameters
    ----------
    df : DataFrame
        With the ``group`` column.
    label : str or (n,) array
        Label column name, or the labels.
    test_size : float
        Fraction of rows in the test part, in (0, 0.5].
    seed : int

    Returns
    -------
    train_idx, test_idx : (n_train,), (n_test,) int
        Positional indices into ``df``.
    """
    if not 0.0 < test_size <= 0.5:
        raise InputError(None, f"test_size must be in (0, 0.5], got {test_size}", key="test_size")
    y = _labels(df, label)
    groups = df[group].to_numpy()
    k = max(2, int(round(1.0 / test_size)))
    folds = grouped_folds(y, groups, k, seed)
    sizes = np.array([len(te) for _, te in folds]) / len(y)
    tr, te = folds[int(np.argmin(np.abs(sizes - test_size)))]
    return np.sort(tr), np.sort(te)


def random_split(df: pd.DataFrame, label, test_size: float = 0.2, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Row-wise stratified random split: the paper's setting, LEAKY here.

    Executions of one candidate share their features, so the same feature vector
    lands on both sides; kept only to show the effect of that leakage.
    """
    y = _labels(df, label)
    idx = np.arange(len(y))
    _, counts = np.unique(y, return_counts=True)
    strat = y if counts.min() >= 2 else None
    tr, te = train_test_split(idx, test_size=test_size, random_state=int(seed) % (2**32), stratify=strat)
    return np.sort(tr), np.sort(te)
