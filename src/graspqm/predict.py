"""Rank new candidate grasps by predicted success: the trained model put to use.

Given a hand, an object mesh (anything the objects stage accepts) and a model logged by
the models stage, :func:`rank_grasps` generates candidates, computes the seven metrics,
normalises them with that hand's thresholds and orders the candidates by the model's
success probability (P(stable) for a binary model, P(robust) for a 3-category one).
"""

from __future__ import annotations

import logging
import os
import tempfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd

from .errors import InputError
from .hands import load_hand
from .io import read_parquet
from .metrics import candidate_metrics
from .objects import load_object
from .planning.candidates import sample_candidates
from .planning.sampler_params import SamplerParams
from .stages.objects import run_prepare_object
from .thresholds import normalise
from .tracking import load_model

log = logging.getLogger(__name__)

#: The tracking store :func:`resolve_tracking_uri` falls back to: the study's, relative to the working directory.
DEFAULT_STORE = Path("results") / "mlflow.db"

#: The class whose probability ranks the candidates, per label scheme.
SUCCESS_CLASS = {"binary": "stable", "category3": "robust", "robust_vs_fragile": "robust",
                 "robust_vs_futile": "robust"}


def resolve_tracking_uri(model_uri: str | os.PathLike, tracking_uri: str | None = None,
                         store: str | os.PathLike = DEFAULT_STORE) -> str | None:
    """The tracking URI to resolve ``model_uri`` with.

    ``tracking_uri`` when given; else ``$MLFLOW_TRACKING_URI``; else the study's store
    ``results/mlflow.db`` when it exists; None for a local model directory, which needs
    none. Never MLflow's own default, which would create ``./mlflow.db``.

    Raises
    ------
    InputError
        A ``runs:/`` or ``models:/`` URI and no store to resolve it in.
    """
    if tracking_uri:
        return tracking_uri
    if os.environ.get("MLFLOW_TRACKING_URI"):
        return os.environ["MLFLOW_TRACKING_URI"]
    if Path(str(model_uri)).is_dir():
        return None
    if Path(store).is_file():
        return f"sqlite:///{Path(store).resolve()}"
    raise InputError(model_uri, f"no tracking store to look the model up in: {store} does not exist here; "
                     "give --tracking-uri (e.g. sqlite:///<study>/results/mlflow.db) or set MLFLOW_TRACKING_URI, "
                     "or run from the study's folder", key="tracking_uri")


def model_metadata(model_uri: str | os.PathLike, tracking_uri: str | None = None) -> dict[str, Any]:
    """The ``graspqm_*`` metadata a logged model carries (hands, features, label scheme, classes)."""
    import mlflow
    from mlflow.models import Model, get_model_info

    text = str(model_uri)
    if tracking_uri:
        mlflow.set_tracking_uri(tracking_uri)
    try:
        meta = Model.load(text).metadata if Path(text).is_dir() else get_model_info(text).metadata
    except Exception as e:  # mlflow raises several types for a bad URI or path
        where = f" in the tracking store {tracking_uri}" if tracking_uri else ""
        raise InputError(text, f"cannot read the model{where}: {_short(e)}", key="model") from None
    meta = dict(meta or {})
    if "graspqm_hands" not in meta or "graspqm_features" not in meta:
        raise InputError(text, "not a graspqm model (no graspqm_hands/graspqm_features metadata)", key="model")
    return meta


def _short(e: Exception, n: int = 300) -> str:
    text = " ".join(str(e).split())
    return text if len(text) <= n else text[: n - 3] + "..."


def rank_grasps(
    sidecar: str | os.PathLike,
    mesh_path: str | os.PathLike,
    model_uri: str | os.PathLike,
    thresholds_path: str | os.PathLike,
    *,
    scale: float = 1.0,
    mass: float = 0.2,
    n_candidates: int = 50,
    seed: int = 0,
    candidate_params: Mapping[str, Any] | None = None,
    metric_params: Mapping[str, Any] | None = None,
    tracking_uri: str | None = None,
    workdir: str | os.PathLike | None = None,
) -> pd.DataFrame:
    """Candidates of ``sidecar``'s hand on a mesh, ranked by predicted success.

    Parameters
    ----------
    sidecar : path
        The hand's sidecar YAML; the model must have been trained on this hand.
    mesh_path : path
        OBJ/STL/PLY; ``scale`` turns its units into metres.
    model_uri : str or path
        ``models:/...``, ``runs:/<run id>/<model name>`` or a local MLflow model directory.
    thresholds_path : path
        ``results/{hand}/thresholds.parquet`` of the study the model came from.
    mass : float
        Object mass, kg (only for the object's properties; the metrics do not use it).
    n_candidates : int
        Accepted candidates to generate.
    tracking_uri : str, optional
        Where ``runs:/`` and ``models:/`` URIs are looked up (:func:`resolve_tracking_uri`).

    Returns
    -------
    DataFrame
        One row per candidate, best first: the candidates table's columns, the raw and
        normalised metrics, ``p_success`` and ``rank`` (1 = best).
    """
    hand = load_hand(sidecar)
    tracking_uri = resolve_tracking_uri(model_uri, tracking_uri)
    meta = model_metadata(model_uri, tracking_uri)
    if hand.name not in meta["graspqm_hands"]:
        raise InputError(model_uri, f"the model was trained for hand(s) {meta['graspqm_hands']}, not {hand.name!r}",
                         key="hand")
    thresholds = read_parquet(thresholds_path)
    thresholds = thresholds[thresholds["hand"] == hand.name]
    if thresholds.empty:
        raise InputError(thresholds_path, f"no thresholds for hand {hand.name!r}", key="hand")
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        out = Path(tmp) / "object"
        run_prepare_object(mesh_path, out, name=Path(mesh_path).stem.lower() or "object", scale=scale,
                           variants={"standard": {"mass": mass}}, friction=0.5, cache_dir=Path(tmp) / "cache",
                           log=log)
        obj = load_object(out)
        cands, summary = sample_candidates(hand, obj, n_accepted=n_candidates, seed=seed,
                                           params=SamplerParams.from_config(candidate_params), log=log)
    if cands.empty:
        raise InputError(mesh_path, f"no candidate of {hand.name} was accepted on this object "
                         f"({summary.set_index('reason')['count'].to_dict()})", key="candidates")
    metrics = candidate_metrics(cands, obj.properties, hand, **dict(metric_params or {}))
    norm = normalise(metrics.drop(columns=["n_contacts"]), thresholds)
    features = list(meta["graspqm_features"])
    X = norm.assign(n_contacts=cands["n_contacts"].to_numpy(float),
                    force_closure=norm["force_closure"].astype(float))[features].astype(float)
    model = load_model(model_uri, tracking_uri)
    classes = [str(c) for c in model.classes_]
    positive = SUCCESS_CLASS[meta.get("graspqm_label_scheme", "binary")]
    if positive not in classes:
        raise InputError(model_uri, f"model classes {classes} lack {positive!r}", key="model")
    p = model.predict_proba(X)[:, classes.index(positive)]
    ranked = pd.concat([cands.reset_index(drop=True), norm.drop(columns=["grasp_id"]).reset_index(drop=True)], axis=1)
    ranked["p_success"] = p
    ranked = ranked.sort_values("p_success", ascending=False, kind="stable").reset_index(drop=True)
    ranked["rank"] = np.arange(1, len(ranked) + 1)
    return ranked
