"""benchmarks/press_direction.py: the direction in which a hand's hold presses a planned contact."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from graspqm.hands import load_hand

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("press_direction", REPO / "benchmarks/press_direction.py")
pd_mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(pd_mod)


def _cand(gid, links, points, normals, q):
    return {"grasp_id": gid, "px": 0.0, "py": 0.0, "pz": 0.0, "qx": 0.0, "qy": 0.0, "qz": 0.0, "qw": 1.0,
            "contact_links": links, "contact_points": list(np.ravel(points)), "contact_normals": list(np.ravel(normals)),
            "q_final": q, "family": "precision"}


def test_a_jaw_pad_presses_along_its_closing_direction_and_a_locked_barrett_proximal_does_not():
    jaw = load_hand(REPO / "config/hands/parallel_jaw/hand.yaml")
    # the right pad closes toward -x (its joint opens along +x, closing decreases the opening)
    cands = pd.DataFrame([_cand("in", ["pj_finger_right"], [[0.02, 0, 0.1]], [[-1.0, 0, 0]], [0.02, 0.02]),
                          _cand("out", ["pj_finger_right"], [[0.02, 0, 0.1]], [[1.0, 0, 0]], [0.02, 0.02]),
                          _cand("tilted", ["pj_finger_right"], [[0.02, 0, 0.1]], [[-1.0, 1.0, 0]], [0.02, 0.02])])
    c = pd_mod.press_cosines(jaw, cands).set_index("grasp_id")["cos"]
    assert c["in"] == pytest.approx(1.0) and c["out"] == pytest.approx(-1.0)
    assert c["tilted"] == pytest.approx(np.cos(np.pi / 4))
    barrett = load_hand(REPO / "config/hands/barrett/hand.yaml")
    q = [0.0, 0.8, 0.8, 0.0, 0.8, 0.8, 0.8, 0.8]
    # the TorqueSwitch locks the proximal once closed: no gripping joint moves a proximal link; the palm is skipped
    cands = pd.DataFrame([_cand("prox", ["palm", "bh_f1_prox", "bh_f2_dist"], [[0, 0, 0.05], [0.05, 0, 0.08],
                                                                           [-0.05, 0, 0.1]],
                                [[0, 0, 1.0], [-1.0, 0, 0], [1.0, 0, 0]], q)])
    c = pd_mod.press_cosines(barrett, cands)
    assert list(c["link"]) == ["bh_f1_prox", "bh_f2_dist"]
    assert c["cos"].iloc[0] == 0.0 and c["cos"].iloc[1] != 0.0  # the distal grips: it moves its contact point


def test_touching_at_lift_counts_nominal_voting_executions_by_press_bin():
    press = pd.DataFrame({"grasp_id": ["g", "g"], "link": ["a", "b"], "cos": [-0.5, 0.9]})
    cands = pd.DataFrame({"grasp_id": ["g"], "family": ["precision"]})
    execs = pd.DataFrame({"grasp_id": ["g", "g", "g"], "nominal": [True, True, False],
                          "outcome": ["stable", "excluded", "stable"], "realised_links": [["b"], [], ["a", "b"]]})
    d = pd_mod.touching_at_lift(press, cands, execs).assign(hand="h")
    assert d["touching"].tolist() == [False, True]  # one nominal voting execution: a not touching, b touching
    t = pd_mod.table(d)
    assert t[["press_cosine", "planned_contacts", "touching_at_lift"]].values.tolist() == [["<0: moves out", 1, 0.0],
                                                                                       ["0.5-1", 1, 1.0]]
