"""Physics you can check by hand: friction limits, the hold each hand applies, which joint locks when.

Real pybullet runs, with short lifts and holds; each test says the number it checks
and where it comes from.
"""

from __future__ import annotations

import logging
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml
from scipy.spatial.transform import Rotation

from graspqm.hands import joint_caps, load_hand
from graspqm.objects import load_object
from graspqm.planning.candidates import sample_candidates
from graspqm.realised import compare_to_plan
from graspqm.simulation import Protocol, Trial, World, execute
from graspqm.stages.objects import run_prepare_object

REPO = Path(__file__).resolve().parents[3]
G = 9.81
MU = 0.5            # object friction; the hand's is 1 and Bullet multiplies them
GRIP_SCALE = 0.1    # the jaw's 70 N scaled to 7 N per pad
#: a slow lift: its peak acceleration (5.77 h / T^2 = 0.24 m/s^2) adds 2.4 % to g
SLOW = {"hold_seconds": 0.5, "lift_height": 0.06, "lift_speed": 0.05, "grip_scale": GRIP_SCALE}


def _palm_above(obj, height, pose_id=0):
    """Palm pointing down at the table frame point (0, 0, height), in the object frame."""
    T = np.asarray(obj.properties.stable_poses[pose_id].transform)
    P = np.eye(4)
    P[:3, :3] = Rotation.from_euler("x", np.pi).as_matrix()
    P[:3, 3] = [0.0, 0.0, height]
    O = np.linalg.inv(T) @ P
    return O[:3, 3], Rotation.from_matrix(O[:3, :3]).as_quat()


@pytest.fixture(scope="module")
def jaw():
    return load_hand(REPO / "config/hands/parallel_jaw/hand.yaml")


@pytest.fixture(scope="module")
def friction_box(tmp_path_factory, jaw):
    """A 5 cm cube whose two variants weigh 0.6 and 1.2 x the most two pads of force F can carry, 2 mu F / g.

    0.6, not 0.8: in pybullet the grip holds every run up to 0.7 x and is erratic from 0.75 to 0.9 x
    (a 1 um move of the grasp flips it; benchmarks/results/friction_limit.md); from 1.0 x it always drops.
    """
    F = float(joint_caps(jaw)[0][0]) * GRIP_SCALE
    m_max = 2 * MU * F / G
    d = tmp_path_factory.mktemp("fbox")
    trimesh.creation.box((0.05, 0.05, 0.05)).export(d / "box.obj")
    run_prepare_object(d / "box.obj", d / "out", name="box", friction=MU,
                       variants={"below": {"mass": 0.6 * m_max}, "above": {"mass": 1.2 * m_max}})
    return load_object(d / "out")


def test_jaw_holds_a_mass_below_the_friction_limit_and_drops_one_above(friction_box, jaw):
    pos, quat = _palm_above(friction_box, 0.025 + 0.045)
    pr = Protocol.from_dict(SLOW)
    with World(friction_box, jaw, pr, ["below", "above"]) as w:
        rows = {v: execute(w, Trial(pos, quat, 0.05, np.array([0.04, 0.04]), 0, v, np.zeros(6), MU), 0.06)
                for v in ("below", "above")}
    assert rows["below"]["outcome"] == "stable", rows["below"]
    assert rows["above"]["outcome"] == "unstable", rows["above"]
    assert rows["above"]["failure_mode"] in ("slipped_during_lift", "not_lifted", "dropped_during_hold")


def test_each_gripping_pad_presses_with_the_sidecar_force(friction_box, jaw):
    """Blocked by the box, a pad under velocity control applies exactly its cap."""
    pos, quat = _palm_above(friction_box, 0.025 + 0.045)
    pr = Protocol.from_dict({**SLOW, "hold_seconds": 0.1})
    seen = {}

    def watch(world):
        if world.phase == "squeeze":
            seen["tau"] = world.joint_states()[1]

    with World(friction_box, jaw, pr, ["below"]) as w:
        w.observer = watch
        execute(w, Trial(pos, quat, 0.05, np.array([0.04, 0.04]), 0, "below", np.zeros(6), MU), 0.06)
        caps = w.caps
    np.testing.assert_allclose(caps, 70.0 * GRIP_SCALE)
    np.testing.assert_allclose(np.abs(seen["tau"]), caps, rtol=1e-3)


def test_the_sidecar_max_effort_overrules_the_urdf_effort_with_a_warning(tmp_path, caplog):
    src = REPO / "config/hands/parallel_jaw"
    shutil.copytree(src, tmp_path / "pj")
    sidecar = tmp_path / "pj/hand.yaml"
    data = yaml.safe_load(sidecar.read_text())
    data["dofs"]["grip"]["max_effort"] = 30.0
    sidecar.write_text(yaml.safe_dump(data))
    hand = load_hand(sidecar)
    assert np.all(hand.efforts != 30.0)  # the URDF says otherwise
    with caplog.at_level(logging.WARNING, logger="graspqm.hands"):
        caps, close = joint_caps(hand)
    np.testing.assert_allclose(caps, 30.0)
    assert close.all()
    assert str(sidecar) in caplog.text and "hand.urdf" in caplog.text and "max_effort" in caplog.text


@pytest.fixture(scope="module")
def cylinder(tmp_path_factory):
    """A standing cylinder, 4 cm in radius and 12 cm tall."""
    d = tmp_path_factory.mktemp("cyl")
    trimesh.creation.cylinder(radius=0.04, height=0.12, sections=48).export(d / "cyl.obj")
    run_prepare_object(d / "cyl.obj", d / "out", name="cyl", friction=MU,
                       variants={"light": {"mass": 0.2}, "fixed": {"mass": 1000.0}}, max_stable_poses=1)
    return load_object(d / "out")


def _phase_log(world, joints):
    """An observer recording the named joints' values per protocol phase."""
    log: dict[str, list] = {}

    def watch(w):
        q = w.joint_states()[0]
        log.setdefault(w.phase, []).append(q[joints].copy())

    world.observer = watch
    return log


def _fingertip_candidates(hand, obj, tips, n=40):
    # the precision family's fingertip grasps (closed from the open hand, the case these tests check by hand)
    cands, _ = sample_candidates(hand, obj, n_accepted=n, seed=3, families={"precision": 1.0})
    keep = [set(links) <= set(tips) and len(links) >= 2 for links in cands["contact_links"]]
    return cands[np.array(keep) & cands["feasible"].map(lambda f: bool(f[0])).to_numpy()]


def _trial(row, variant):
    return Trial(np.array([row.px, row.py, row.pz]), np.array([row.qx, row.qy, row.qz, row.qw]), float(row.standoff),
                 np.asarray(row.q_open, dtype=float), 0, variant, np.zeros(6), MU)


def test_barrett_distal_touch_locks_the_proximal_and_it_stays_locked_through_the_hold(cylinder):
    hand = load_hand(REPO / "config/hands/barrett/hand.yaml")
    tips = ["bh_f1_dist", "bh_f2_dist", "bh_f3_dist"]
    cands = _fingertip_candidates(hand, cylinder, tips)
    assert len(cands) >= 1, "the planner gave no fingertip-only grasp of the cylinder"
    row = cands.iloc[0]
    prox = [hand.joint_index(j) for j in ("bh_j12", "bh_j22", "bh_j32")]
    pr = Protocol.from_dict({"hold_seconds": 0.5, "lift_height": 0.06, "early_exit": False})
    with World(cylinder, hand, pr, ["light"]) as w:
        log = _phase_log(w, prox)
        res = execute(w, _trial(row, "light"), 0.06)
    planned = np.asarray(row.q_final)[prox]
    closed = log["close"][-1]
    # the distal touch stopped each finger where the plan did (within a degree)
    np.testing.assert_allclose(closed, planned, atol=np.radians(1.0))
    # the TorqueSwitch keeps the proximal locked: no travel in the squeeze, the lift or the hold
    for phase in ("squeeze", "lift", "hold"):
        drift = np.abs(np.asarray(log[phase]) - closed).max()
        assert drift < np.radians(1.0), (phase, np.degrees(drift))
    assert res["closing_shift_mm"] >= 0


def test_sdh_fingertip_grasp_on_a_fixed_cylinder_keeps_its_contacts_through_the_squeeze(cylinder):
    hand = load_hand(REPO / "config/hands/sdh/hand.yaml")
    tips = ["sdh_f1_dist", "sdh_f2_dist", "sdh_f3_dist"]
    cands = _fingertip_candidates(hand, cylinder, tips)
    assert len(cands) >= 1, "the planner gave no fingertip-only grasp of the cylinder"
    row = cands.iloc[0]
    pr = Protocol.from_dict({"hold_seconds": 0.2, "lift_height": 0.02})
    with World(cylinder, hand, pr, ["fixed"]) as w:
        res = execute(w, _trial(row, "fixed"), 0.02)
    res.update(grasp_id=row.grasp_id, trial=0, nominal=True)
    import pandas as pd

    cmp = compare_to_plan(pd.DataFrame([res]), cands)
    assert cmp["same_links"].iloc[0], (res["realised_links"], list(row.contact_links))
    assert res["closing_shift_mm"] < 1.0  # 1000 kg: it does not move
    assert cmp["max_offset_mm"].iloc[0] < 5.0, cmp


def test_a_touch_on_a_link_outside_the_contact_links_counts_for_its_contact_link_ancestor(cylinder):
    # the Barrett's spread knuckles sit inside the palm with their tops flush with its face: the
    # planner knows only the contact links, so the realised grasp records such a touch as the palm's
    hand = load_hand(REPO / "config/hands/barrett/hand.yaml")
    with World(cylinder, hand, Protocol(), ["light"]) as w:
        palm = w.link_index["palm"]
        assert w.grasp_link[w.link_index["bh_f1_knuckle"]] == palm
        assert w.grasp_link[w.link_index["bh_f2_knuckle"]] == palm
        for name in hand.contact_links:
            assert w.grasp_link[w.link_index[name]] == w.link_index[name]
        # a fingertip's touch is the fingertip's, not its proximal link's
        assert w.grasp_link[w.link_index["bh_f3_dist"]] != w.link_index["bh_f3_prox"]
