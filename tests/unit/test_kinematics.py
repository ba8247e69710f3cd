"""Forward kinematics against the published figures; Jacobians against finite differences."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from graspqm.hands import load_hand
from graspqm.kinematics import fk, joint_axes, joint_jacobian, kinematic_tree, point_jacobian

HANDS_DIR = Path(__file__).resolve().parents[2] / "config" / "hands"
MM = 1e-3


@pytest.fixture(scope="module")
def hands():
    return {h: load_hand(HANDS_DIR / h / "hand.yaml") for h in ("barrett", "sdh", "parallel_jaw")}


def _pos(T, link, i=0, local=(0.0, 0.0, 0.0)):
    return (T[link][i] @ np.r_[local, 1.0])[:3]


def test_fk_returns_batched_frames_with_palm_at_identity(hands):
    m = hands["barrett"]
    q = m.q_from_a(np.zeros((3, m.n_a)))
    T = fk(m, q)
    assert set(T) == set(m.link_names)
    assert all(v.shape == (3, 4, 4) for v in T.values())
    np.testing.assert_allclose(T["palm"], np.broadcast_to(np.eye(4), (3, 4, 4)))
    for v in T.values():  # rigid transforms
        R = v[:, :3, :3]
        np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)


@pytest.mark.parametrize("where", ["zero", "upper", "random"])
def test_barrett_link_lengths_match_published_figures(hands, where):
    m = hands["barrett"]
    lim = m.dof_limits
    a = {"zero": lim[:, 0], "upper": lim[:, 1],
         "random": np.random.default_rng(0).uniform(lim[:, 0], lim[:, 1])}[where]
    T = fk(m, m.q_from_a(a[None]))
    for f in ("f1", "f2", "f3"):
        prox, dist = _pos(T, f"bh_{f}_prox"), _pos(T, f"bh_{f}_dist")
        tip = _pos(T, f"bh_{f}_dist", local=(0, 0, 59 * MM))
        assert np.linalg.norm(dist - prox) == pytest.approx(70 * MM, abs=1e-9)
        assert np.linalg.norm(tip - dist) == pytest.approx(59 * MM, abs=1e-9)
    for f, x in (("f1", 25 * MM), ("f2", -25 * MM)):  # spread axis -> proximal axis: 50 mm in the palm plane
        spread_axis = _pos(T, f"bh_{f}_knuckle")
        np.testing.assert_allclose(spread_axis, [x, 0, 0], atol=1e-12)
        assert np.linalg.norm(_pos(T, f"bh_{f}_prox") - spread_axis) == pytest.approx(50 * MM, abs=1e-9)
    np.testing.assert_allclose(_pos(T, "bh_f3_prox"), [0, 50 * MM, 0], atol=1e-12)


def test_barrett_fingertips_at_zero_match_analytic_positions(hands):
    m = hands["barrett"]
    T = fk(m, m.q_from_a(np.zeros((1, 4))))
    s, c = math.sin(math.radians(42)), math.cos(math.radians(42))
    tol = 1e-7  # the sidecar's offset 0.733038 rad is 42 deg to 3e-7 rad
    # flat hand: proximal links radially outward in the palm plane (-y for F1, F2; +y for the
    # thumb), fingertips bent 42 deg up, toward the approach axis +z
    np.testing.assert_allclose(_pos(T, "bh_f1_dist", local=(0, 0, 0.059)), [0.025, -0.12 - 0.059 * c, 0.059 * s],
                               atol=tol)
    np.testing.assert_allclose(_pos(T, "bh_f2_dist", local=(0, 0, 0.059)), [-0.025, -0.12 - 0.059 * c, 0.059 * s],
                               atol=tol)
    np.testing.assert_allclose(_pos(T, "bh_f3_dist", local=(0, 0, 0.059)), [0, 0.12 + 0.059 * c, 0.059 * s],
                               atol=tol)


def test_barrett_finger_points_along_the_approach_axis_at_90_deg(hands):
    m = hands["barrett"]
    a = np.zeros((1, 4))
    a[0, m.dof_index("f3_flex")] = math.radians(90)
    T = fk(m, m.q_from_a(a))
    np.testing.assert_allclose(_pos(T, "bh_f3_dist") - _pos(T, "bh_f3_prox"), [0, 0, 0.07], atol=1e-7)


@pytest.mark.parametrize("hand, dof, value, angles", [
    ("barrett", "spread", 0, (0, 180, 180)), ("barrett", "spread", 60, (120, 120, 120)),
    ("barrett", "spread", 90, (180, 90, 90)),
    ("sdh", "rot", 0, (0, 180, 180)), ("sdh", "rot", 60, (120, 120, 120)), ("sdh", "rot", 90, (180, 90, 90)),
])
def test_preshape_turns_closing_directions_as_published(hands, hand, dof, value, angles):
    """Angles between the fingers' closing directions (f1-f2, f1-thumb, f2-thumb) in the palm plane."""
    m = hands[hand]
    a = np.zeros(m.n_a)
    a[m.dof_index(dof)] = math.radians(value)
    lim = m.dof_limits
    for k, d in enumerate(m.dofs):  # flex every close DOF a little, inward
        if d.role == "close":
            a[k] = min(lim[k, 1], math.radians(45)) if d.close_direction > 0 else a[k]
    T = fk(m, m.q_from_a(a[None]))
    dirs = []
    for f in m.fingers.values():
        base, tip = _pos(T, f.links[0]), _pos(T, f.links[-1])
        d = (tip - base)[:2]
        dirs.append(d / np.linalg.norm(d))
    got = [math.degrees(math.acos(np.clip(dirs[i] @ dirs[j], -1, 1))) for i, j in ((0, 1), (0, 2), (1, 2))]
    np.testing.assert_allclose(got, angles, atol=1e-6)


def test_fingers_close_toward_the_approach_axis(hands):
    """Flexing moves every fingertip toward the palm's z axis (radial distance shrinks)."""
    for m in hands.values():
        a0 = m.open_dofs()
        a1 = a0.copy()
        for k, d in enumerate(m.dofs):
            if d.role == "close":
                a1[k] += d.close_direction * (0.2 if m.dof_type(d.name) == "revolute" else 0.01)
        T = fk(m, m.q_from_a(np.stack([a0, a1])))
        for f in m.fingers.values():
            tip0, tip1 = _pos(T, f.links[-1], 0), _pos(T, f.links[-1], 1)
            assert np.linalg.norm(tip1[:2]) < np.linalg.norm(tip0[:2]), (m.name, f.name)


def test_sdh_bases_and_links_match_published_coordinates(hands):
    m = hands["sdh"]
    T = fk(m, m.q_from_a(np.zeros((1, m.n_a))))
    for f, xy in (("f1", (19.05, 33.0)), ("f2", (19.05, -33.0)), ("f3", (-38.11, 0.0))):
        np.testing.assert_allclose(_pos(T, f"sdh_{f}_base") / MM, [xy[0], xy[1], 0.0], atol=1e-9)
        prox, dist = _pos(T, f"sdh_{f}_prox"), _pos(T, f"sdh_{f}_dist")
        assert np.linalg.norm(prox - _pos(T, f"sdh_{f}_base")) == pytest.approx(16.5 * MM, abs=1e-12)
        assert np.linalg.norm(dist - prox) == pytest.approx(86.5 * MM, abs=1e-12)
        tip = _pos(T, f"sdh_{f}_dist", local=(0, 0, 68.5 * MM))
        assert np.linalg.norm(tip - dist) == pytest.approx(68.5 * MM, abs=1e-12)
    # the palm's base (mounting flange) is 74.5 mm below the knuckles
    assert m.link_meshes("palm").bounds[0, 2] == pytest.approx(-74.5 * MM)
    # rotating fingers 1 and 2 leaves their bases where they are
    a = np.zeros((1, m.n_a))
    a[0, m.dof_index("rot")] = math.radians(90)
    T2 = fk(m, m.q_from_a(a))
    np.testing.assert_allclose(_pos(T2, "sdh_f1_prox"), _pos(T, "sdh_f1_prox"), atol=1e-12)


def test_parallel_jaw_gap_is_twice_the_opening(hands):
    m = hands["parallel_jaw"]
    T = fk(m, m.q_from_a(np.array([[0.0], [0.04]])))
    assert _pos(T, "pj_finger_right", 0)[0] - _pos(T, "pj_finger_left", 0)[0] == pytest.approx(0.0)
    assert _pos(T, "pj_finger_right", 1)[0] - _pos(T, "pj_finger_left", 1)[0] == pytest.approx(0.08)


# ---------------------------------------------------------------- Jacobians


def _random_points_on(m, link, T, rng):
    """(g, 3) palm-frame points fixed on ``link`` (inside its collision box), and their local coordinates."""
    mesh = m.link_meshes(link)
    lo, hi = mesh.bounds if len(mesh.vertices) else (np.zeros(3), np.zeros(3))
    g = T[link].shape[0]
    local = rng.uniform(lo, hi, size=(g, 3))
    return np.einsum("gij,gj->gi", T[link][:, :3, :3], local) + T[link][:, :3, 3], local


def _moved(m, q, link, local):
    T = fk(m, q)[link]
    return np.einsum("gij,gj->gi", T[:, :3, :3], local) + T[:, :3, 3]


@pytest.mark.parametrize("hand", ["barrett", "sdh", "parallel_jaw"])
def test_jacobians_match_central_finite_differences(hands, hand):
    m = hands[hand]
    rng = np.random.default_rng(11)
    g, h = 6, 1e-6
    lim = m.dof_limits
    a = rng.uniform(lim[:, 0], lim[:, 1], size=(g, m.n_a))
    q = m.q_from_a(a)
    T = fk(m, q)
    for link in m.link_names:
        if link == m.palm_link:
            continue
        p, local = _random_points_on(m, link, T, rng)
        Jq = joint_jacobian(m, q, link, p)
        Ja = point_jacobian(m, q, link, p)
        assert Jq.shape == (g, 3, m.n_q) and Ja.shape == (g, 3, m.n_a)
        for j in range(m.n_q):
            dq = np.zeros(m.n_q)
            dq[j] = h
            fd = (_moved(m, q + dq, link, local) - _moved(m, q - dq, link, local)) / (2 * h)
            np.testing.assert_allclose(Jq[:, :, j], fd, atol=1e-7, err_msg=f"{hand} {link} joint {j}")
        for k in range(m.n_a):
            da = np.zeros(m.n_a)
            da[k] = h
            fd = (_moved(m, m.q_from_a(a + da), link, local) - _moved(m, m.q_from_a(a - da), link, local)) / (2 * h)
            np.testing.assert_allclose(Ja[:, :, k], fd, atol=1e-7, err_msg=f"{hand} {link} dof {k}")


def test_barrett_flexion_column_is_proximal_plus_ratio_times_distal(hands):
    m = hands["barrett"]
    a = np.radians([[30, 50, 20, 70]])
    q = m.q_from_a(a)
    p = _pos(fk(m, q), "bh_f1_dist", local=(0, 0, 0.05))[None]
    Jq = joint_jacobian(m, q, "bh_f1_dist", p)
    Ja = point_jacobian(m, q, "bh_f1_dist", p)
    j12, j13 = m.joint_index("bh_j12"), m.joint_index("bh_j13")
    np.testing.assert_allclose(Ja[:, :, 1], Jq[:, :, j12] + 0.333333 * Jq[:, :, j13], atol=1e-12)
    assert np.abs(Ja[:, :, 2:]).max() == 0  # other fingers' DOFs do not move finger 1


DEEP_URDF = """<?xml version="1.0"?>
<robot name="deep">
  <link name="palm"><collision><geometry><box size="0.05 0.05 0.01"/></geometry></collision></link>
  <link name="l1"><collision><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.01" length="0.04"/></geometry></collision></link>
  <link name="l2"><collision><origin xyz="0 0 0.02"/><geometry><box size="0.01 0.01 0.04"/></geometry></collision></link>
  <link name="l3"/>
  <link name="l4"><collision><geometry><sphere radius="0.01"/></geometry></collision></link>
  <link name="side"><collision><geometry><box size="0.01 0.01 0.01"/></geometry></collision></link>
  <joint name="c1" type="continuous"><parent link="palm"/><child link="l1"/>
    <origin xyz="0.01 0.02 0.0" rpy="0.3 -0.2 0.5"/><axis xyz="0 0 1"/></joint>
  <joint name="p2" type="prismatic"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.04" rpy="0 0.4 0"/><axis xyz="1 1 0"/><limit lower="-0.02" upper="0.03" effort="5" velocity="0.1"/></joint>
  <joint name="f3" type="fixed"><parent link="l2"/><child link="l3"/><origin xyz="0 0.01 0.04" rpy="0.2 0 0"/></joint>
  <joint name="r4" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0 0 0.01" rpy="0 0 0"/><axis xyz="0 1 1"/><limit lower="-1" upper="2" effort="1" velocity="1"/></joint>
  <joint name="s5" type="revolute"><parent link="palm"/><child link="side"/>
    <origin xyz="-0.02 0 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


def test_deep_tree_with_continuous_prismatic_fixed_joints_matches_finite_differences(tmp_path):
    (tmp_path / "hand.urdf").write_text(DEEP_URDF)
    side = {"urdf": "hand.urdf", "palm_link": "palm", "closing": {"strategy": "tactile_stop"},
            "dofs": {"a": {"role": "close", "joints": {"c1": [1.0, 0.0], "r4": [-0.5, 0.1]}},
                     "b": {"role": "close", "joints": {"p2": [1.0, 0.0]}},
                     "c": {"role": "preshape", "joints": {"s5": [2.0, 0.0]}}},
            # the finger names only its own-motor joint: tactile_stop refuses a motor shared by two of a finger's
            # joints (c1 and r4 are coupled), and the kinematics under test do not depend on the fingers
            "fingers": {"f": {"dofs": ["b"], "joints": ["p2"], "links": ["l2"]}},
            "contact_links": ["palm", "l1", "l2", "l4"]}
    (tmp_path / "hand.yaml").write_text(yaml.safe_dump(side))
    m = load_hand(tmp_path / "hand.yaml")
    assert m.joint_names == ["c1", "p2", "r4", "s5"]
    np.testing.assert_allclose(m.limits[0], [-math.pi, math.pi])
    rng = np.random.default_rng(5)
    g, h = 4, 1e-6
    a = rng.uniform(m.dof_limits[:, 0], m.dof_limits[:, 1], size=(g, m.n_a))
    q = m.q_from_a(a)
    T = fk(m, q)
    origins, axes = joint_axes(m, q)
    np.testing.assert_allclose(np.linalg.norm(axes, axis=-1), 1.0)
    for link in ("l1", "l2", "l3", "l4", "side"):
        local = rng.uniform(-0.01, 0.01, size=(g, 3))
        p = np.einsum("gij,gj->gi", T[link][:, :3, :3], local) + T[link][:, :3, 3]
        Jq = joint_jacobian(m, q, link, p)
        for j in range(m.n_q):
            dq = np.zeros(m.n_q)
            dq[j] = h
            fd = (_moved(m, q + dq, link, local) - _moved(m, q - dq, link, local)) / (2 * h)
            np.testing.assert_allclose(Jq[:, :, j], fd, atol=1e-7, err_msg=f"{link} joint {j}")
        Ja = point_jacobian(m, q, link, p)
        for k in range(m.n_a):
            da = np.zeros(m.n_a)
            da[k] = h
            fd = (_moved(m, m.q_from_a(a + da), link, local) - _moved(m, m.q_from_a(a - da), link, local)) / (2 * h)
            np.testing.assert_allclose(Ja[:, :, k], fd, atol=1e-7, err_msg=f"{link} dof {k}")
    # the side branch does not move the finger, and vice versa
    assert np.abs(joint_jacobian(m, q, "l4", p)[:, :, 3]).max() == 0
    assert np.abs(joint_jacobian(m, q, "side", p)[:, :, :3]).max() == 0


def test_fk_rejects_wrong_number_of_joints(hands):
    with pytest.raises(ValueError, match=r"q must be \(g, 8\)"):
        fk(hands["barrett"], np.zeros((2, 7)))


@pytest.mark.parametrize("hand", ["barrett", "sdh", "parallel_jaw"])
def test_fk_agrees_with_pybullet_link_frames(hands, hand):
    import pybullet as p

    m = hands[hand]
    rng = np.random.default_rng(2)
    a = rng.uniform(m.dof_limits[:, 0], m.dof_limits[:, 1])
    q = m.q_from_a(a[None])
    T = fk(m, q)
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(m.urdf_path), useFixedBase=True, physicsClientId=cid)
        names = {}
        for i in range(p.getNumJoints(body, physicsClientId=cid)):
            info = p.getJointInfo(body, i, physicsClientId=cid)
            names[info[12].decode()] = i
            if info[1].decode() in m.joint_names:
                p.resetJointState(body, i, q[0, m.joint_index(info[1].decode())], physicsClientId=cid)
        for link, i in names.items():
            state = p.getLinkState(body, i, computeForwardKinematics=True, physicsClientId=cid)
            # index 4, 5: the URDF link frame (0, 1 are the centre of mass)
            np.testing.assert_allclose(state[4], T[link][0, :3, 3], atol=1e-6, err_msg=link)
            R = np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            np.testing.assert_allclose(R, T[link][0, :3, :3], atol=1e-6, err_msg=link)
    finally:
        p.disconnect(cid)


def test_the_kinematic_tree_is_made_once_per_hand_and_kept_by_kinematics(hands):
    barrett = hands["barrett"]
    tree = kinematic_tree(barrett)
    assert kinematic_tree(barrett) is tree
    assert kinematic_tree(hands["sdh"]) is not tree
    assert not hasattr(barrett, "_kin")  # the hand model carries no kinematics state
    again = load_hand(HANDS_DIR / "barrett" / "hand.yaml")  # another model of the same hand: its own tree
    assert kinematic_tree(again) is not tree
    assert [j.name for j in kinematic_tree(again).order] == [j.name for j in tree.order]
