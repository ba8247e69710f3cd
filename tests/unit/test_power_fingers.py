"""benchmarks/power_fingers.py: power candidates counted by distinct fingers touching, with force closure and labels."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("power_fingers", REPO / "benchmarks/power_fingers.py")
pf = importlib.util.module_from_spec(spec)
spec.loader.exec_module(pf)


def test_power_candidates_are_counted_by_distinct_fingers_with_their_force_closure_and_labels(tmp_path):
    res = tmp_path / "results"
    (res / "hands" / "h").mkdir(parents=True)
    (res / "hands" / "h" / "hand.json").write_text(json.dumps(
        {"name": "h", "fingers": {"f1": {"links": ["p1", "d1"]}, "f2": {"links": ["p2", "d2"]}}}))
    (res / "h" / "o").mkdir(parents=True)
    ids = [f"h:o:{k}" for k in range(4)]
    # two links of one finger count once; a precision candidate is left out
    pd.DataFrame({"grasp_id": ids, "family": ["power", "power", "power", "precision"],
                  "contact_links": [["palm", "p1", "d1"], ["palm", "p1", "d2"], ["palm", "d1", "p2"], ["p1", "p2"]]}
                 ).to_parquet(res / "h" / "o" / "candidates.parquet")
    pd.DataFrame({"grasp_id": ids, "force_closure": [False, True, False, True]}).to_parquet(
        res / "h" / "o" / "metrics.parquet")
    (res / "datasets").mkdir()
    pd.DataFrame({"grasp_id": ids * 2, "weight_variant": ["w"] * 8,
                  "category": ["futile", "robust", "fragile", "robust"] * 2}).to_parquet(res / "datasets" / "h.parquet")
    t = pf.power_fingers(res).set_index("fingers_touching")
    assert list(t.index) == [1, 2]
    assert t.loc[1, "candidates"] == 1 and t.loc[1, "force_closure"] == 0.0 and t.loc[1, "futile"] == 1.0
    assert t.loc[2, "candidates"] == 2 and t.loc[2, "force_closure"] == 0.5
    assert t.loc[2, "robust"] == 0.5 and t.loc[2, "fragile"] == 0.5 and t.loc[2, "futile"] == 0.0


def test_power_candidates_are_binned_by_the_opposition_of_their_fingers_seen_along_the_approach(tmp_path):
    res = tmp_path / "results"
    (res / "hands" / "h").mkdir(parents=True)
    (res / "hands" / "h" / "hand.json").write_text(json.dumps(
        {"name": "h", "approach_axis": [0, 0, 1],
         "fingers": {"f1": {"links": ["p1", "d1"]}, "f2": {"links": ["p2", "d2"]}}}))
    (res / "h" / "o").mkdir(parents=True)
    ids = [f"h:o:{k}" for k in range(3)]
    # palm frame = object frame (identity quaternion), approach +z: opposite normals (180), at right
    # angles (90), and both contacts on one finger (none)
    normals = [[0, 0, -1, 1, 0, 0, -1, 0, 0], [0, 0, -1, 1, 0, 0, 0, 1, 0], [0, 0, -1, 1, 0, 0, -1, 0, 0]]
    links = [["palm", "d1", "d2"], ["palm", "d1", "p2"], ["palm", "p1", "d1"]]
    pd.DataFrame({"grasp_id": ids, "family": ["power"] * 3, "contact_links": links, "contact_normals": normals,
                  "qx": 0.0, "qy": 0.0, "qz": 0.0, "qw": 1.0}).to_parquet(res / "h" / "o" / "candidates.parquet")
    pd.DataFrame({"grasp_id": ids, "force_closure": [True, False, False]}).to_parquet(res / "h" / "o" / "metrics.parquet")
    (res / "datasets").mkdir()
    pd.DataFrame({"grasp_id": ids, "weight_variant": ["w"] * 3,
                  "category": ["robust", "futile", "futile"]}).to_parquet(res / "datasets" / "h.parquet")
    t = pf.power_fingers(res, by=("opposition",)).set_index("opposition")
    assert list(t.index) == ["none", "90-120", "150-180"]
    assert t.loc["150-180", "robust"] == 1.0 and t.loc["150-180", "force_closure"] == 1.0
    assert t.loc["90-120", "futile"] == 1.0 and t.loc["none", "candidates"] == 1
