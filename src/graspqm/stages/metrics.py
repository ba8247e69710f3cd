"""The metrics stages (``workflow/rules/metrics.smk``): the planned metrics, the thresholds, the
normalised metrics and the metrics of the realised grasps."""

from __future__ import annotations

import logging
import time

import pandas as pd

from ..errors import InputError
from ..hands import load_hand
from ..io import read_parquet, write_parquet
from ..metrics import candidate_metrics
from ..objects import load_object
from ..realised import MATCH_TOL, realised_metrics
from ..thresholds import NORMALISED, fit_thresholds, normalise, spearman_matrix


def run_compute_metrics(candidates_path, object_files, sidecar, out_path, *, params=None, log=None) -> pd.DataFrame:
    """Workflow entry: ``results/{hand}/{object}/metrics.parquet`` from the candidates.

    ``object_files`` is an :class:`graspqm.objects.ObjectFiles` (the rule's declared inputs)
    or a stage folder ``results/objects/{object}/``.
    """
    log = log or logging.getLogger(__name__)
    params = dict(params or {})
    unknown = set(params) - {"mu", "cone_edges", "soft_finger"}
    if unknown:
        raise InputError(None, f"unknown key(s) {sorted(unknown)}", key="metrics")
    t0 = time.perf_counter()
    candidates = read_parquet(candidates_path)
    obj = load_object(object_files)
    hand = load_hand(sidecar)
    df = candidate_metrics(candidates, obj.properties, hand, **params)
    seconds = time.perf_counter() - t0
    log.info("%d candidates -> metrics in %.2f s (%.0f grasps/s)", len(df), seconds, len(df) / max(seconds, 1e-9))
    log.info("degenerate grasps by case: %s", df.attrs.get("degenerate_counts", {}))
    write_parquet(df, out_path)
    return df


def run_fit_thresholds(metric_paths, hand, out_thresholds, out_correlation, *, params=None, log=None):
    """Workflow entry: ``results/{hand}/thresholds.parquet`` and the Spearman matrix over a hand's objects."""
    log = log or logging.getLogger(__name__)
    params = dict(params or {})
    frames = [read_parquet(p) for p in metric_paths]
    df = pd.concat(frames, ignore_index=True)
    thr = fit_thresholds(df, hand, columns=NORMALISED, **params)
    corr = spearman_matrix(df)
    log.info("%s: thresholds over %d candidates of %d objects (%s)", hand, len(df), len(frames), params or "defaults")
    log.info("\n%s", thr.to_string(index=False))
    write_parquet(thr, out_thresholds)
    write_parquet(corr.reset_index(names="metric"), out_correlation)
    return thr, corr


def run_normalise(metrics_path, thresholds_path, out_path, *, log=None):
    """Workflow entry: ``metrics_norm.parquet`` = the raw metrics plus ``*_norm`` columns."""
    df = read_parquet(metrics_path)
    thr = read_parquet(thresholds_path)
    out = normalise(df, thr)
    if log:
        log.info("normalised %d grasps with %s", len(out), thresholds_path)
    write_parquet(out, out_path)
    return out


def run_compute_realised_metrics(executions_path, candidates_path, object_files, sidecar, out_path, *, params=None,
                                 log: logging.Logger | None = None) -> pd.DataFrame:
    """Workflow entry: ``results/{hand}/{object}/metrics_realised.parquet``.

    ``object_files`` is an :class:`graspqm.objects.ObjectFiles` (the rule's declared inputs)
    or a stage folder ``results/objects/{object}/``.
    """
    log = log or logging.getLogger(__name__)
    t0 = time.perf_counter()
    executions = read_parquet(executions_path)
    candidates = read_parquet(candidates_path)
    obj = load_object(object_files)
    df = realised_metrics(executions, candidates, obj.properties, load_hand(sidecar), mesh=obj.mesh,
                          **dict(params or {}))
    n_nominal = int((executions["nominal"] & (executions["outcome"] != "excluded")).sum())
    log.info("%d nominal non-excluded executions -> %d realised grasps in %.2f s; %d follow the plan within "
             "%.0f mm (%d of the planned patch), median closing shift %.1f mm", n_nominal, len(df),
             time.perf_counter() - t0, int(df["follows_plan"].sum()) if len(df) else 0, 1000 * MATCH_TOL,
             int(df["follows_plan_patch"].sum()) if len(df) else 0,
             float(df["closing_shift_mm"].median()) if len(df) else float("nan"))
    write_parquet(df, out_path)
    return df
