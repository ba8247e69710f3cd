"""Shared fixtures: small synthetic tables with a planted signal.

Nothing here simulates physics: the executions are drawn so that the success
probability of a candidate is a known function of two of its metrics, which a
classifier must find to beat the majority baseline.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

SEVEN = ("Q_A1", "Q_B1", "Q_B2", "Q_B3", "Q_C2", "Q_D1", "Q_D2")


def synthetic_tables(
    n_grasps: int = 120,
    n_trials: int = 6,
    hand: str = "barrett",
    objects: tuple[str, ...] = ("box", "bottle", "mug"),
    seed: int = 0,
    p_excluded: float = 0.05,
    sharpness: float = 10.0,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(executions, metrics) for one hand: success probability = sigmoid(sharpness * (Q_A1 + Q_D1 - 1)).

    The candidates' metrics are uniform in [0, 1]; every candidate is executed
    ``n_trials`` times, each trial excluded with probability ``p_excluded``.
    """
    rng = np.random.default_rng(seed)
    ids = [f"{hand}:{objects[i % len(objects)]}:{i:05d}" for i in range(n_grasps)]
    q = rng.uniform(0.0, 1.0, size=(n_grasps, len(SEVEN)))
    metrics = pd.DataFrame(q, columns=[f"{m}_norm" for m in SEVEN])
    for j, m in enumerate(SEVEN):
        metrics[m] = q[:, j] * 10.0  # "raw" values: any monotone map of the normalised ones
    metrics.insert(0, "grasp_id", ids)
    metrics["epsilon_norm"] = rng.uniform(0.0, 1.0, n_grasps)
    metrics["force_closure"] = rng.uniform(size=n_grasps) < 0.7
    metrics["n_contacts"] = rng.integers(2, 7, n_grasps)
    metrics["family"] = rng.choice(["power", "precision", "antipodal"], n_grasps)
    for f in ("power", "precision", "antipodal"):
        metrics[f"family_{f}"] = (metrics["family"] == f).astype(np.int64)
    p = 1.0 / (1.0 + np.exp(-sharpness * (q[:, 0] + q[:, 5] - 1.0)))
    rows = []
    for i, gid in enumerate(ids):
        for t in range(n_trials):
            excluded = rng.uniform() < p_excluded
            stable = rng.uniform() < p[i]
            outcome = "excluded" if excluded else ("stable" if stable else "unstable")
            rows.append(dict(
                grasp_id=gid, hand=hand, object=objects[i % len(objects)], trial=t, stable_pose=t % 2,
                weight_variant="light" if t % 3 else "heavy",
                noise_dx=0.0, noise_dy=0.0, noise_dz=0.0, noise_rx=0.0, noise_ry=0.0, noise_rz=0.0, friction=0.5,
                outcome=outcome,
                failure_mode="approach_collision" if excluded else ("" if stable else "slipped_during_lift"),
                lift_height=0.15, sim_seconds=4.0, steps=960, wall_seconds=0.1,
            ))
    return pd.DataFrame(rows), metrics


@pytest.fixture(scope="session")
def synthetic_dataset() -> pd.DataFrame:
    """A labelled dataset (graspqm.labels.build_dataset) over two hands with a planted signal."""
    from graspqm.labels import build_dataset

    e1, m1 = synthetic_tables(n_grasps=150, hand="barrett", seed=1)
    e2, m2 = synthetic_tables(n_grasps=90, hand="sdh", seed=2)
    dataset, _ = build_dataset([e1, e2], [m1, m2])
    return dataset


@pytest.fixture
def tables_factory():
    """The :func:`synthetic_tables` factory, for tests that need their own sizes."""
    return synthetic_tables


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """The tiny study run once for real (tests/workflow, and tests/cluster's reference); tests read its outputs."""
    from tests.workflow.conftest import snakemake

    workdir = tmp_path_factory.mktemp("tiny")
    proc = snakemake(workdir)
    return workdir, proc
