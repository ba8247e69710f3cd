"""The metrics stages as the workflow runs them: ``workflow/scripts/fit_thresholds.py`` on tiny metric tables."""

from __future__ import annotations

import numpy as np
import pandas as pd

from graspqm.io import read_parquet, write_parquet
from graspqm.thresholds import NORMALISED, fit_thresholds, spearman_matrix


def _metrics(n: int, offset: float) -> pd.DataFrame:
    """``n`` grasps of one object: each of the normalised metrics a ramp, two of them in opposite directions."""
    x = offset + np.arange(float(n))
    df = pd.DataFrame({name: x**2 for name in NORMALISED})
    df["Q_A1"] = x
    df["Q_B1"] = -x
    return df


def test_fit_thresholds_script_writes_the_hands_thresholds_and_correlation(run_script, tmp_path):
    a, b = _metrics(51, 0.0), _metrics(50, 51.0)  # two objects: together the ramp 0..100
    write_parquet(a, tmp_path / "a" / "metrics.parquet")
    write_parquet(b, tmp_path / "b" / "metrics.parquet")
    out = tmp_path / "out"
    run_script("fit_thresholds",
               input={"metrics": [tmp_path / "a" / "metrics.parquet", tmp_path / "b" / "metrics.parquet"]},
               output={"thresholds": out / "thresholds.parquet", "correlation": out / "metric_correlation.parquet"},
               params={"thresholds": {"lower": 1, "method": "percentile", "upper": 99}},
               wildcards={"hand": "barrett"}, log=[tmp_path / "log.txt"])

    thr = read_parquet(out / "thresholds.parquet")
    both = pd.concat([a, b], ignore_index=True)
    pd.testing.assert_frame_equal(thr, fit_thresholds(both, "barrett", columns=NORMALISED), check_exact=True)
    row = thr.set_index("metric").loc["Q_A1"]
    assert (row["lower"], row["upper"], row["n"], row["hand"]) == (1.0, 99.0, 101, "barrett")  # over both objects

    corr = read_parquet(out / "metric_correlation.parquet").set_index("metric")
    pd.testing.assert_frame_equal(corr, spearman_matrix(both), check_names=False, check_exact=True)
    assert corr.loc["Q_A1", "Q_B1"] == -1.0 and corr.loc["Q_A1", "Q_C2"] == 1.0
    assert "barrett: thresholds over 101 candidates of 2 objects" in (tmp_path / "log.txt").read_text()
