"""benchmarks/rest_offsets.py: the plan's table against the physics' rest, on a box whose answer is known."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
import trimesh

from graspqm.hands import load_hand
from graspqm.objects import load_object
from graspqm.simulation import Protocol
from graspqm.stages.objects import run_prepare_object

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("rest_offsets", REPO / "benchmarks/rest_offsets.py")
ro = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ro)


def test_a_box_rests_one_collision_margin_above_the_plans_table(tmp_path):
    # a 5 cm cube: its convex part is the mesh itself, so the physics rests it on every face without
    # tilting, one collision margin (1 mm for pybullet's convex meshes, test_contact_margin.py) above
    # the plan's table, less the few hundredths of a millimetre its weight presses the contact in
    trimesh.creation.box((0.05, 0.05, 0.05)).export(tmp_path / "box.obj")
    run_prepare_object(tmp_path / "box.obj", tmp_path / "out", name="box", variants={"light": {"mass": 0.1}},
                       friction=0.5)
    obj = load_object(tmp_path / "out")
    rows = ro.offsets(obj, load_hand(REPO / "config/hands/barrett/hand.yaml"), Protocol())
    assert len(rows) == len(obj.properties.stable_poses) >= 1
    for r in rows:
        assert r["ok"]
        assert 0.95 < r["table_offset_mm"] <= 1.0
        assert r["tilt_deg"] < 0.1
        assert r["parts_below_mm"] == pytest.approx(-r["mesh_gap_mm"])  # the part is the mesh
        assert r["mesh_gap_mm"] == pytest.approx(r["table_offset_mm"], abs=0.05)  # flat bottom: any corner is lowest
