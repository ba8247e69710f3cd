"""benchmarks/contact_offsets.py: planned-vs-realised contact offsets split along the planned normal and across it."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pandas as pd
import pytest

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("contact_offsets", REPO / "benchmarks/contact_offsets.py")
co = importlib.util.module_from_spec(spec)
spec.loader.exec_module(co)


def test_offsets_split_into_the_normal_and_the_tangential_part_on_touching_links_of_nominal_executions():
    # planned: two contacts, normals into the object along -x and +y
    cands = pd.DataFrame({"grasp_id": ["g"], "contact_links": [["a", "b"]],
                          "contact_points": [[0.05, 0.0, 0.0, 0.0, -0.05, 0.0]],
                          "contact_normals": [[-1.0, 0.0, 0.0, 0.0, 1.0, 0.0]],
                          "q_final": [[0.1, 0.2, 0.3]]})
    # realised: a 1 mm outside its plan and 2 mm up; b not touching; c touching but not planned
    execs = pd.DataFrame({"grasp_id": ["g", "g", "g"], "nominal": [True, False, True],
                          "outcome": ["stable", "stable", "excluded"],
                          "realised_links": [["a", "c"]] * 3,
                          "realised_points": [[0.051, 0.0, 0.002, 0.0, 0.0, 0.0]] * 3,
                          "realised_q": [[0.1, 0.2 + math.radians(2.0), 0.3 - math.radians(1.0)]] * 3})
    d = co.contact_offsets(cands, execs, {"a": [1, 2]})
    assert list(d["link"]) == ["a"]  # one nominal, non-excluded execution; b did not touch, c was not planned
    r = d.iloc[0]
    assert r["normal_mm"] == pytest.approx(-1.0)  # outside the planned point: against the inward normal
    assert r["tangential_mm"] == pytest.approx(2.0)
    assert r["offset_mm"] == pytest.approx(math.sqrt(5.0))
    assert r["turn_deg"] == pytest.approx(3.0)
    s = co.summarise(d)
    assert s["contacts"] == 1 and s["within_tol"] == 1.0


def test_finger_chains_run_from_the_finger_root_down_to_the_link():
    hand = {"joints": [{"name": "spread", "child": "knuckle"}, {"name": "j1", "child": "prox"},
                       {"name": "j2", "child": "dist"}, {"name": "k1", "child": "other"}],
            "fingers": {"f": {"joints": ["j1", "j2"], "links": ["prox", "dist"]},
                        "g": {"joints": ["k1"], "links": ["other"]}}}
    assert co.finger_chains(hand) == {"prox": [1], "dist": [1, 2], "other": [3]}


def test_moving_the_realised_points_back_by_the_margin_puts_them_on_the_plan():
    # planned at x = 50 mm with the normal into the object along -x; realised 1 mm outside (x = 51 mm)
    cands = pd.DataFrame({"grasp_id": ["g"], "contact_links": [["a"]], "contact_points": [[0.05, 0.0, 0.0]],
                          "contact_normals": [[-1.0, 0.0, 0.0]]})
    execs = pd.DataFrame({"grasp_id": ["g"], "trial": [0], "nominal": [True], "outcome": ["stable"],
                          "realised_links": [["a"]], "realised_points": [[0.051, 0.0, 0.004]],
                          "realised_normals": [[-2.0, 0.0, 0.0]]})  # not unit: normalised first
    moved = co.moved_by_margin(execs)
    assert moved["realised_points"].iloc[0] == pytest.approx([0.050, 0.0, 0.004])
    assert execs["realised_points"].iloc[0] == [0.051, 0.0, 0.004]  # the input is left alone
    t = co.margin_table([("h", cands, execs)])
    # 4.12 mm as recorded, 4 mm moved back: both within 5 mm, one execution that follows its plan
    assert t.to_dict("records") == [{"hand": "h", "executions": 1, "follows_plan": 1.0,
                                     "follows_plan_margin_removed": 1.0, "contacts_within_tol": 1.0,
                                     "contacts_within_tol_margin_removed": 1.0}]


def test_missing_links_are_counted_per_family_on_nominal_voting_executions():
    cands = pd.DataFrame({"grasp_id": ["p", "q"], "family": ["precision", "power"],
                          "contact_links": [["a", "b"], ["palm", "a", "b"]],
                          "contact_points": [[[0.0, 0, 0], [1.0, 0, 0]], [[0.0, 0, 0], [0.0, 1, 0], [0.0, 0, 1]]]})
    execs = pd.DataFrame({"grasp_id": ["p", "p", "q", "q"], "trial": [0, 1, 0, 1], "nominal": [True, True, True, False],
                          "outcome": ["unstable", "excluded", "stable", "stable"],
                          "realised_links": [["a"], [], ["palm", "a", "b"], ["a"]],
                          "realised_points": [[[0.0, 0, 0]], [], [[0.0, 0, 0], [0.0, 1, 0], [0.0, 0, 1]], [[0.0, 0, 0]]],
                          "closing_shift_mm": [0.5, 0.0, 1.0, 9.0]})
    d = co.missing_links(cands, execs)
    assert d[["family", "missing", "touching_links", "stable"]].values.tolist() == [["precision", True, 1, False],
                                                                                 ["power", False, 3, True]]
    t = co.missing_table({"h": [d]})
    assert t[["family", "a_planned_link_missing", "executions", "share_of_family"]].values.tolist() == [
        ["power", False, 1, 1.0], ["precision", True, 1, 1.0]]
