"""The candidates stage (``workflow/rules/candidates.smk``): plan one hand x object's candidate grasps."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import pandas as pd

from ..hands import load_hand
from ..io import write_parquet
from ..objects import load_object
from ..planning.candidates import sample_candidates
from ..planning.sampler_params import SamplerParams

LOG = logging.getLogger(__name__)


def run_sample_candidates(sidecar: str | os.PathLike, object_dir: str | os.PathLike,
                          out_candidates: str | os.PathLike, out_summary: str | os.PathLike,
                          params: dict | None = None, seed: int = 0,
                          log: logging.Logger | None = None) -> pd.DataFrame:
    """Workflow entry: load the hand and the prepared object, plan, write both tables atomically.

    Parameters
    ----------
    sidecar : the hand's ``hand.yaml``
    object_dir : ``results/objects/{object}/`` (mesh, convex parts, properties)
    out_candidates, out_summary : Parquet paths
    params : the config's ``candidates`` section (see :meth:`SamplerParams.from_config`)
    seed : the config seed
    """
    log = log or LOG
    hand = load_hand(sidecar)
    obj = load_object(object_dir)
    sp = SamplerParams.from_config(params)
    df, summary = sample_candidates(hand, obj, sp.n_accepted, seed, sp, log=log)
    write_parquet(df, Path(out_candidates))
    write_parquet(summary, Path(out_summary))
    log.info("wrote %s (%d rows) and %s", out_candidates, len(df), out_summary)
    return df
