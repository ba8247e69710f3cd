"""benchmarks/antipodal_check.py: the antipodal family's candidates split by their planned contacts."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("antipodal_check", REPO / "benchmarks/antipodal_check.py")
ac = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ac)


def _cand(gid, points, normals):
    return {"grasp_id": gid, "object": "o", "contact_points": list(np.ravel(points)),
            "contact_normals": list(np.ravel(normals)), "n_contacts": len(points)}


def test_a_squeeze_across_a_line_is_a_cone_pair_and_offset_opposed_pads_are_opposed_only():
    inward = [[1.0, 0, 0], [-1.0, 0, 0]]  # left contact pushed toward +x, right toward -x
    t = np.radians(40.0)
    cands = pd.DataFrame([
        _cand("line", [[-0.02, 0, 0], [0.02, 0, 0]], inward),               # 0 deg: both tests
        _cand("offset", [[-0.002, -0.01, 0], [0.002, 0.01, 0]], inward),     # a 4 mm wall, 20 mm apart sideways
        _cand("slanted", [[-0.02, 0, 0], [0.02, 0, 0]], [[np.cos(t), np.sin(t), 0], [-np.cos(t), np.sin(t), 0]]),
    ])
    assert ac.opposition_angle(cands.loc[0, "contact_normals"], 2) == pytest.approx(0.0, abs=1e-6)
    assert ac.opposition_angle(cands.loc[2, "contact_normals"], 2) == pytest.approx(80.0)
    c = ac.classify(cands, 0.5).set_index("grasp_id")
    assert c.loc["line", "cone"] and c.loc["line", "opposed"]
    assert not c.loc["offset", "cone"] and c.loc["offset", "opposed"]  # the line is 79 deg off the normals
    assert not c.loc["slanted", "cone"] and not c.loc["slanted", "opposed"]  # 80 deg > 2 atan 0.5 = 53 deg
    ds = pd.DataFrame({"grasp_id": ["line"] * 2 + ["offset"] * 4 + ["slanted"] * 2,
                       "binary": ["stable", "stable", "stable", "unstable", "excluded", "stable", "unstable", "unstable"]})
    (row,) = ac.table("h", ac.classify(cands, 0.5), ds)
    assert row["candidates"] == 3 and row["cone"] == pytest.approx(0.333) and row["opposed"] == pytest.approx(0.667)
    assert row["success_cone"] == 1.0 and row["votes_cone"] == 2
    assert row["success_opposed_only"] == pytest.approx(0.667) and row["votes_opposed_only"] == 3  # excluded: no vote
    assert row["success_neither"] == 0.0
