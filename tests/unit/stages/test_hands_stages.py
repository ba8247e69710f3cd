"""The hands stage as the workflow runs it: ``workflow/scripts/check_hand.py`` on a bundled hand."""

from __future__ import annotations

import json
from pathlib import Path

from graspqm.hands import load_hand

HANDS = Path(__file__).resolve().parents[3] / "config" / "hands"


def test_check_hand_script_writes_the_hand_summary(run_script, tmp_path):
    sidecar = HANDS / "parallel_jaw" / "hand.yaml"
    out = tmp_path / "hands" / "parallel_jaw" / "hand.json"
    run_script("check_hand", input={"sidecar": sidecar}, output={"summary": out}, log=[tmp_path / "log.txt"])

    summary = json.loads(out.read_text())
    model = load_hand(sidecar)
    assert summary["name"] == "parallel_jaw" and summary["closing"]["strategy"] == "parallel_jaw"
    assert sorted(summary["pybullet_joint_index"]) == sorted(model.joint_names)  # every joint seen by pybullet
    assert sorted(summary["force_caps"]) == sorted(model.joint_names)
    assert all(cap > 0 for cap in summary["force_caps"].values())
    assert "hand parallel_jaw:" in (tmp_path / "log.txt").read_text()
