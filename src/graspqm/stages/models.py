"""The models stages (``workflow/rules/models.smk``): the MLflow store, one model-selection job, the tables.

A model-selection job runs each experiment (:func:`graspqm.learning.models.run_experiment`) and logs it
(:func:`graspqm.tracking.log_experiment`): :func:`select_and_log`, the one place the two meet.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from ..io import read_parquet, write_json, write_parquet
from ..learning.experiments import ExperimentSpec
from ..learning.models import InsufficientData, run_experiment
from ..tables import write_all_tables, write_confusions
from ..tracking import RunContext, init_store, log_experiment, logged_model_uri, training_dataset


def run_init_mlflow(uri, experiment, artifacts, out_json, *, log=None) -> str:
    """Workflow entry: create the MLflow store and the study's experiment once, before any model job logs to it."""
    log = log or logging.getLogger(__name__)
    exp_id = init_store(uri, experiment, artifacts)
    log.info("MLflow store %s, experiment %r (id %s)", uri, experiment, exp_id)
    write_json({"tracking_uri": uri, "experiment": experiment, "experiment_id": exp_id}, out_json)
    return exp_id


def run_select_models(dataset_path, specs, out_results, *, tracking_uri, experiment, study, hands, objects,
                      config_digest, seed, cv_folds=5, test_size=0.2, log=None) -> pd.DataFrame:
    """Workflow entry: one model-selection job (a dataset x label scheme x feature set).

    ``specs`` are :meth:`ExperimentSpec.to_dict` dicts (the rule's params, so that
    editing one classifier's grid reruns only the jobs that use it).
    """
    log = log or logging.getLogger(__name__)
    dataset = read_parquet(dataset_path)
    specs = [ExperimentSpec.from_dict(s) for s in specs]
    context = RunContext(uri=tracking_uri, experiment=experiment, study=study, hands=list(hands),
                         objects=list(objects), config_digest=config_digest, test_size=test_size,
                         dataset_source=str(Path(dataset_path).resolve()))
    t0 = time.perf_counter()
    rows = []
    skipped = 0
    logged_dataset = training_dataset(dataset, specs[0].dataset, context.dataset_source) if specs else None
    for k, spec in enumerate(specs, 1):
        try:
            df = select_and_log(dataset, [spec], context, seed=seed, cv_folds=cv_folds, test_size=test_size,
                                mlflow_dataset=logged_dataset)
        except InsufficientData as e:
            skipped += 1
            log.warning("[%d/%d] skipped: %s", k, len(specs), e)
            row = {k_: v for k_, v in spec.to_dict().items() if k_ != "grid"}
            rows.append(pd.DataFrame([{**row, "status": "skipped", "reason": str(e)}]))
            continue
        df["status"], df["reason"] = "ok", ""
        r = df.iloc[0]
        log.info("[%d/%d] %s: cv %.3f +- %.3f, test %.3f (baseline %.3f), %.1f s", k, len(specs), spec.name,
                 r["cv_mean"], r["cv_std"], r["test_accuracy"], r["baseline_accuracy"], time.perf_counter() - t0)
        rows.append(df)
    out = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame()
    log.info("%d experiments run, %d skipped for too little data", len(specs) - skipped, skipped)
    write_parquet(out, out_results)
    return out


def select_and_log(dataset: pd.DataFrame, specs: Sequence[ExperimentSpec], context: RunContext, *, seed: int,
                   cv_folds: int = 5, test_size: float = 0.2, mlflow_dataset=None, **kwargs) -> pd.DataFrame:
    """Run and log every spec of one workflow job; return its rows of the results frame.

    Parameters
    ----------
    dataset : DataFrame
        The dataset the specs name.
    specs : sequence of ExperimentSpec
        Usually one job's: :func:`graspqm.learning.experiments.group_specs`.
    context : RunContext
    mlflow_dataset : mlflow.data.Dataset, optional
        ``dataset`` as :func:`graspqm.tracking.training_dataset` made it (made here when not given).
    seed, cv_folds, test_size, **kwargs
        Passed to :func:`graspqm.learning.models.run_experiment`.

    Returns
    -------
    DataFrame
        :meth:`ExperimentResult.summary` per spec, plus ``run_id`` and ``model_uri``.
    """
    rows = []
    for spec in specs:
        result = run_experiment(dataset, spec, seed=seed, cv_folds=cv_folds, test_size=test_size, **kwargs)
        if mlflow_dataset is None:
            mlflow_dataset = training_dataset(dataset, spec.dataset, context.dataset_source)
        run_id = log_experiment(result, spec, context, dataset=mlflow_dataset)
        rows.append({**result.summary(), "run_id": run_id, "model_uri": logged_model_uri(context.uri, run_id),
                     # true labels as rows; kept in the results table for the report's figures
                     "confusion": result.confusion.to_json(orient="split")})
    return pd.DataFrame(rows)


def run_make_tables(results_paths, out_dir, *, table1_dataset=None, table2_dataset=None, log=None):
    """Workflow entry: gather every model job's results; write ``results.parquet`` and the tables."""
    results = pd.concat([read_parquet(p) for p in results_paths], ignore_index=True)
    write_parquet(results, Path(out_dir) / "model_results.parquet")
    ok = results["status"].eq("ok") if "status" in results else pd.Series(True, index=results.index)
    if log and (~ok).any():
        log.warning("%d of %d experiments were skipped for too little data; they are left out of the tables",
                    int((~ok).sum()), len(results))
    files = write_all_tables(results[ok], out_dir, table1_dataset, table2_dataset)
    for name, path in write_confusions(results[ok], out_dir, table2_dataset).items():
        files.setdefault("confusion", []).append(path)
    if log:
        log.info("%d experiments -> %s", len(results), sorted(str(f) for fs in files.values() for f in fs))
    return results
