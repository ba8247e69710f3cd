"""The simulation stages (``workflow/rules/simulate.smk``): execute a shard, gather the shards.

File I/O only: the shard's physics is :func:`graspqm.simulation.run_shard`, the gather's
checks :func:`graspqm.simulation.gather`.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Mapping, Sequence

import pandas as pd

from ..hands import load_hand
from ..io import read_parquet, write_parquet
from ..objects import load_object
from ..simulation.shard import LOG, gather, run_shard

__all__ = ["run_gather", "run_simulate_shard"]


def run_simulate_shard(
    candidates_path: str | Path,
    object_dir: str | Path,
    sidecar: str | Path,
    out: str | Path,
    *,
    variants: Sequence[str],
    shard: int,
    n_shards: int,
    protocol: Mapping[str, Any] | None = None,
    perturbations: Mapping[str, Any] | None = None,
    seed: int = 0,
    log: logging.Logger | None = None,
    exclusion_policy: str = "paper",
) -> pd.DataFrame:
    """Workflow entry: load candidates, object and hand, run :func:`run_shard`, write the shard Parquet atomically."""
    candidates = read_parquet(candidates_path)
    df = run_shard(candidates, load_object(object_dir), load_hand(sidecar), variants, int(shard), int(n_shards),
                   protocol, perturbations, int(seed), log, exclusion_policy)
    write_parquet(df, out)
    return df


def run_gather(
    shard_files: Sequence[str | Path],
    out: str | Path,
    candidates_path: str | Path | None = None,
    log: logging.Logger | None = None,
) -> pd.DataFrame:
    """Workflow entry: :func:`gather` the shard files (checking against the candidates) and write one table."""
    log = log or LOG
    candidates = read_parquet(candidates_path, columns=["grasp_id", "candidate"]) if candidates_path else None
    df = gather(shard_files, candidates)
    write_parquet(df, out)
    counts = df.groupby(["outcome", "failure_mode"]).size().to_dict() if len(df) else {}
    log.info("%d executions from %d shards: %s", len(df), len(shard_files), counts)
    return df
