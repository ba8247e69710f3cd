"""benchmarks/palm_reach.py: the first touch of two translating meshes, and the palm-side links."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import trimesh

from graspqm.hands import load_hand

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("palm_reach", REPO / "benchmarks/palm_reach.py")
pr = importlib.util.module_from_spec(spec)
spec.loader.exec_module(pr)


def test_first_touch_of_a_plate_moving_onto_a_box_and_past_a_sphere():
    palm = trimesh.creation.box(extents=(0.1, 0.1, 0.02))
    box = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    up = np.array([[0.0, 0.0, 1.0]])
    # the plate starts 0.5 m down the line and moves along +z: its top face (z + 0.01) meets the
    # box's bottom face (z = -0.02) after 0.5 - 0.03 m
    assert pr.first_touch(palm, box, np.eye(3)[None], up, 0.5)[0] == pytest.approx(0.47, abs=1e-9)
    # a vertex of the object on a face of the plate: a sphere's lowest point
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    assert pr.first_touch(palm, ball, np.eye(3)[None], up, 0.5)[0] == pytest.approx(0.5 - 0.01 - 0.03, abs=1e-6)
    # a plate beside the box's line misses it
    side = palm.copy().apply_translation((0.2, 0.0, 0.0))
    assert np.isinf(pr.first_touch(side, box, np.eye(3)[None], up, 0.5)[0])


def test_the_palm_side_is_the_palm_and_the_links_no_closing_joint_moves():
    sdh = pr.palm_side(load_hand(REPO / "config/hands/sdh/hand.yaml"))
    assert sorted(sdh) == ["palm", "sdh_f1_base", "sdh_f2_base", "sdh_f3_base"]
    # the SDH's finger bases stand 16.5 mm proud of the palm face (palm frame z = 0, approach +z)
    assert max(m.bounds[1, 2] for ln, m in sdh.items() if ln != "palm") == pytest.approx(0.0165, abs=1e-6)
    assert sdh["palm"].bounds[1, 2] == pytest.approx(0.0, abs=1e-6)
    barrett = pr.palm_side(load_hand(REPO / "config/hands/barrett/hand.yaml"))
    assert "palm" in barrett and not any("dist" in ln or "prox" in ln for ln in barrett)
