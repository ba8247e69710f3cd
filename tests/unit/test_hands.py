"""Hand models: bundled URDFs and sidecars, user URDFs with meshes, and the checks."""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from graspqm import hand_builders
from graspqm.errors import InputError
from graspqm.hand_summary import hand_summary
from graspqm.hands import load_hand
from graspqm.kinematics import fk
from graspqm.stages.hands import run_check_hand

HANDS_DIR = Path(__file__).resolve().parents[2] / "config" / "hands"
HANDS = ["barrett", "sdh", "parallel_jaw"]


@pytest.fixture(scope="module")
def barrett():
    return load_hand(HANDS_DIR / "barrett" / "hand.yaml")


@pytest.mark.parametrize("hand", HANDS)
def test_committed_urdf_equals_generator_output(hand):
    committed = (HANDS_DIR / hand / "hand.urdf").read_text()
    assert committed == hand_builders.build_urdf(hand), (
        f"config/hands/{hand}/hand.urdf is stale: run python -m graspqm.hand_builders config/hands")


@pytest.mark.parametrize("hand, n_joints, n_fixed, mass", [
    ("barrett", 8, 0, 1.2), ("sdh", 9, 1, 1.95), ("parallel_jaw", 2, 0, 0.7)])
def test_urdf_loads_in_pybullet_with_expected_joints_and_mass(hand, n_joints, n_fixed, mass):
    import pybullet as p

    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(HANDS_DIR / hand / "hand.urdf"), physicsClientId=cid)
        n = p.getNumJoints(body, physicsClientId=cid)
        types = [p.getJointInfo(body, i, physicsClientId=cid)[2] for i in range(n)]
        total = sum(p.getDynamicsInfo(body, i, physicsClientId=cid)[0] for i in range(-1, n))
    finally:
        p.disconnect(cid)
    assert n == n_joints
    assert types.count(p.JOINT_FIXED) == n_fixed
    assert total == pytest.approx(mass, abs=1e-6)
    model = load_hand(HANDS_DIR / hand / "hand.yaml")
    assert model.n_q == n_joints - n_fixed
    assert model.total_mass == pytest.approx(mass)


@pytest.mark.parametrize("hand", HANDS)
def test_every_link_has_positive_mass_and_inertia(hand):
    links, _ = hand_builders.BUILDERS[hand][0]()
    for link in links:
        com, inertia = hand_builders.link_inertial(link)
        moments = np.linalg.eigvalsh(inertia)
        assert link.mass > 0 and moments.min() > 0
        # triangle inequality of principal moments holds for any real body
        assert moments[0] + moments[1] >= moments[2] * (1 - 1e-9)


def test_barrett_has_four_dofs_and_coupling_matrix(barrett):
    assert barrett.dof_names == ["spread", "f1_flex", "f2_flex", "f3_flex"]
    assert barrett.dof_roles == ["preshape", "close", "close", "close"]
    assert barrett.C.shape == (8, 4) and barrett.b.shape == (8,)
    assert barrett.limits.shape == (8, 2)
    # each joint is driven by exactly one DOF
    assert ((barrett.C != 0).sum(axis=1) == 1).all()
    np.testing.assert_allclose(np.degrees(barrett.dof_limits[1]), [0, 140], atol=1e-4)
    assert barrett.closing.strategy == "breakaway"
    assert barrett.closing.step_rad == pytest.approx(math.radians(1.0))
    np.testing.assert_allclose(np.degrees(barrett.preshapes["spread"]), [0, 30, 60, 90])


def test_barrett_distal_joint_follows_its_coupling(barrett):
    rng = np.random.default_rng(3)
    a = rng.uniform(barrett.dof_limits[:, 0], barrett.dof_limits[:, 1], size=(20, 4))
    q = barrett.q_from_a(a)
    for f, k in (("1", 1), ("2", 2), ("3", 3)):
        prox = q[:, barrett.joint_index(f"bh_j{f}2")]
        dist = q[:, barrett.joint_index(f"bh_j{f}3")]
        np.testing.assert_allclose(prox, a[:, k])
        np.testing.assert_allclose(dist, a[:, k] / 3 + math.radians(42), atol=1e-5)
    np.testing.assert_allclose(q, a @ barrett.C.T + barrett.b)
    # the coupled distal stays within its limits over the whole flexion range
    lim = barrett.limits
    assert (q >= lim[:, 0] - 1e-9).all() and (q <= lim[:, 1] + 1e-9).all()


def test_parallel_jaw_closes_by_decreasing_opening():
    m = load_hand(HANDS_DIR / "parallel_jaw" / "hand.yaml")
    d = m.dof("grip")
    assert d.close_direction == -1 and d.open == pytest.approx(0.04)
    np.testing.assert_allclose(m.open_dofs(), [0.04])
    np.testing.assert_allclose(m.C, [[1.0], [1.0]])


def test_mimic_joint_left_out_of_sidecar_follows_its_leader(tmp_path):
    shutil.copytree(HANDS_DIR / "parallel_jaw", tmp_path / "pj")
    side = tmp_path / "pj" / "hand.yaml"
    raw = yaml.safe_load(side.read_text())
    raw["dofs"]["grip"]["joints"] = {"pj_j_right": [1.0, 0.0]}
    side.write_text(yaml.safe_dump(raw))
    m = load_hand(side)
    np.testing.assert_allclose(m.C, [[1.0], [1.0]])
    assert "pj_j_left" in m.dof("grip").joints


def test_link_meshes_turn_primitives_into_cached_meshes(barrett):
    prox = barrett.link_meshes("bh_f1_prox")
    assert prox.is_watertight
    assert prox.volume == pytest.approx(0.022 * 0.025 * 0.070, rel=1e-6)
    np.testing.assert_allclose(prox.bounds, [[-0.011, -0.0125, 0.0], [0.011, 0.0125, 0.070]], atol=1e-9)
    prox.apply_translation([1, 0, 0])  # a copy: the cache is untouched
    np.testing.assert_allclose(barrett.link_meshes("bh_f1_prox").bounds[0, 0], -0.011)
    sdh = load_hand(HANDS_DIR / "sdh" / "hand.yaml")
    base = sdh.link_meshes("sdh_f1_base")  # a cylinder, 32 sides
    assert base.volume == pytest.approx(math.pi * 0.014**2 * 0.0165, rel=0.01)


# ---------------------------------------------------------------- a user's hand with meshes

USER_URDF = """<?xml version="1.0"?>
<robot name="user">
  <link name="palm">
    <inertial><mass value="0.3"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <collision><origin xyz="0 0 -0.01"/><geometry><box size="0.06 0.06 0.02"/></geometry></collision>
  </link>
  <link name="finger">
    <inertial><mass value="0.05"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <collision><origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><mesh filename="{mesh}" scale="0.001 0.001 0.001"/></geometry></collision>
  </link>
  <link name="tip">
    <collision><geometry><sphere radius="0.005"/></geometry></collision>
  </link>
  <joint name="flex" type="revolute"><parent link="palm"/><child link="finger"/>
    <origin xyz="0.02 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="tip_fixed" type="fixed"><parent link="finger"/><child link="tip"/>
    <origin xyz="0 0 0.04"/></joint>
</robot>
"""

USER_SIDECAR = {
    "name": "user",
    "urdf": "urdf/hand.urdf",
    "palm_link": "palm",
    "approach_axis": [0, 0, 2],
    "closing": {"strategy": "tactile_stop", "step_deg": 2.0},
    "dofs": {"flex": {"role": "close", "joints": {"flex": [1.0, 0.0]}, "open_deg": 0.0}},
    "fingers": {"f": {"dof": "flex", "joints": ["flex"], "links": ["finger", "tip"]}},
    "contact_links": ["palm", "finger", "tip"],
    "preshapes": {},
    "grip": {"mass_kg": 0.35},
}


#: A root link ``base`` with the palm a fixed child 10 cm above it.
MOUNT = """  <link name="base"/>
  <joint name="mount" type="fixed"><parent link="base"/><child link="palm"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/></joint>
</robot>"""


def write_user_hand(root: Path, mesh_ref: str = "../meshes/finger.stl", mounted: bool = False) -> Path:
    """A URDF in root/urdf/ whose finger is an STL box 10 x 10 x 40 mm (in mm) in root/meshes/;
    ``mounted``: the palm is a fixed child of a root link ``base``."""
    (root / "meshes").mkdir(parents=True)
    (root / "urdf").mkdir()
    trimesh.creation.box(extents=[10.0, 10.0, 40.0]).export(root / "meshes" / "finger.stl")
    text = USER_URDF.replace("{mesh}", mesh_ref)
    if mounted:
        text = text.replace("</robot>", MOUNT)
    (root / "urdf" / "hand.urdf").write_text(text)
    side = root / "hand.yaml"
    side.write_text(yaml.safe_dump(USER_SIDECAR))
    return side


@pytest.mark.parametrize("mesh_ref", ["../meshes/finger.stl", "package://myhand/meshes/finger.stl"])
def test_user_urdf_with_mesh_collision_loads_and_gives_fk(tmp_path, mesh_ref):
    side = write_user_hand(tmp_path / "myhand", mesh_ref)
    m = load_hand(side)
    assert m.joint_names == ["flex"] and m.link_names == ["palm", "finger", "tip"]
    np.testing.assert_allclose(m.approach_axis, [0, 0, 1])
    mesh = m.link_meshes("finger")  # mm file scaled to metres, offset by its origin
    np.testing.assert_allclose(mesh.bounds, [[-0.005, -0.005, 0.0], [0.005, 0.005, 0.04]], atol=1e-9)
    T = fk(m, np.array([[0.0], [math.pi / 2]]))
    np.testing.assert_allclose(T["palm"][0], np.eye(4), atol=1e-12)
    np.testing.assert_allclose(T["tip"][0, :3, 3], [0.02, 0, 0.04], atol=1e-12)
    np.testing.assert_allclose(T["tip"][1, :3, 3], [0.06, 0, 0.0], atol=1e-12)  # +y rotation swings z to x


def test_a_palm_that_is_a_fixed_child_of_the_root_is_refused_at_the_check(tmp_path):
    # the simulation holds the hand by its root link: one rule for the check, the planner and the simulation
    side = write_user_hand(tmp_path / "myhand", mounted=True)
    with pytest.raises(InputError, match=r"hand\.yaml \[palm_link\]: palm link 'palm' must be the root link "
                                         r"of hand\.urdf \(its root is 'base'\)"):
        load_hand(side)


def test_user_mesh_file_missing_names_urdf_and_link(tmp_path):
    side = write_user_hand(tmp_path / "h", "../meshes/nope.stl")
    with pytest.raises(InputError, match=r"hand\.urdf \[link finger collision 0\].*nope\.stl"):
        load_hand(side)


# ---------------------------------------------------------------- broken hands


def broken_barrett(tmp_path: Path, sidecar_edit=None, urdf_edit=None) -> Path:
    shutil.copytree(HANDS_DIR / "barrett", tmp_path / "barrett")
    side, urdf = tmp_path / "barrett" / "hand.yaml", tmp_path / "barrett" / "hand.urdf"
    if sidecar_edit:
        raw = yaml.safe_load(side.read_text())
        sidecar_edit(raw)
        side.write_text(yaml.safe_dump(raw))
    if urdf_edit:
        urdf.write_text(urdf_edit(urdf.read_text()))
    return side


def _drop_limit(text: str) -> str:
    start = text.index('<joint name="bh_j12"')
    end = text.index("</joint>", start)
    block = re.sub(r' lower="[^"]*"', "", text[start:end])
    return text[:start] + block + text[end:]


def _set(path, value):
    def edit(raw):
        d = raw
        for k in path[:-1]:
            d = d[k]
        d[path[-1]] = value
    return edit


@pytest.mark.parametrize("sidecar_edit, urdf_edit, file, key, problem", [
    (None, _drop_limit, "hand.urdf", "joint bh_j12 limit", "needs <limit"),
    (_set(["contact_links"], ["palm", "bh_f9_prox"]), None, "hand.yaml", "contact_links[1]", "bh_f9_prox"),
    (_set(["palm_link"], "hand_base"), None, "hand.yaml", "palm_link", "not in hand.urdf"),
    (_set(["dofs", "f1_flex", "joints"], {"bh_j12": [1.0, 0.0], "bh_j99": [0.33, 0.7]}), None,
     "hand.yaml", "dofs.f1_flex.joints.bh_j99", "not in hand.urdf"),
    (_set(["closing", "strategy"], "squeeze"), None, "hand.yaml", "closing.strategy", "unknown closing strategy"),
    (_set(["dofs", "f1_flex", "joints", "bh_j13"], [0.0, 0.733]), None,
     "hand.yaml", "dofs.f1_flex.joints.bh_j13", "ratio is 0"),
    (_set(["dofs", "f2_flex", "joints", "bh_j13"], [0.33, 0.733]), None,
     "hand.yaml", "dofs.f2_flex.joints.bh_j13", "driven by two DOFs"),
    (_set(["fingers", "f1", "links"], ["bh_f1_prox", "bh_f2_dist"]), None,
     "hand.yaml", "fingers.f1.links", "not a chain"),
    (_set(["fingers", "f1", "links"], ["bh_f1_dist", "bh_f1_prox"]), None,
     "hand.yaml", "fingers.f1.links", "not a chain"),
    (_set(["preshapes", "spread_deg"], [0, 200]), None, "hand.yaml", "preshapes.spread", "outside"),
    (_set(["dofs", "spread", "role"], "wiggle"), None, "hand.yaml", "dofs.spread.role", "unknown role"),
    (_set(["families"], {"pinch": {"share": 1.0}}), None, "hand.yaml", "families.pinch", "unknown grasp family"),
    (_set(["contact_links"], ["bh_f1_prox", "bh_f1_dist", "bh_f2_prox", "bh_f2_dist", "bh_f3_prox", "bh_f3_dist"]),
     None, "hand.yaml", "families.power", "needs the palm in contact"),
    (_set(["families", "power", "open_deg"], {"spread": 10}), None, "hand.yaml", "families.power.open_deg.spread",
     "not a close DOF"),
    (_set(["families", "power", "open_deg"], {"f1_flex": 170}), None, "hand.yaml",
     "families.power.open_deg.f1_flex", "outside the DOF's range"),
    (_set(["families", "precision", "open_deg"], {"f1_flex": 10}), None, "hand.yaml", "families.precision",
     "only the power family"),
    (_set(["families", "power", "palm_links"], ["palm", "bh_f1_prox"]), None, "hand.yaml",
     "families.power.palm_links", "moves while closing"),
    (_set(["families", "power", "palm_links"], ["palm", "bh_f1_knuckle"]), None, "hand.yaml",
     "families.power.palm_links", "'bh_f1_knuckle' is not in the contact_links"),
    (_set(["families", "precision", "palm_links"], ["palm"]), None, "hand.yaml", "families.precision.palm_links",
     "only the power family"),
    (_set(["families"], {"power": {"share": 0.0}, "precision": {"share": 0}}), None, "hand.yaml", "families",
     "add up to 0"),
])
def test_broken_hand_raises_input_error_naming_file_and_key(tmp_path, sidecar_edit, urdf_edit, file, key, problem):
    side = broken_barrett(tmp_path, sidecar_edit, urdf_edit)
    with pytest.raises(InputError) as err:
        load_hand(side)
    assert Path(err.value.path).name == file
    assert err.value.key == key
    assert problem in str(err.value)


def test_joint_driven_by_no_dof_is_rejected(tmp_path):
    def drop(raw):
        del raw["dofs"]["f3_flex"]
        del raw["fingers"]["f3"]
    side = broken_barrett(tmp_path, drop)
    with pytest.raises(InputError, match=r"'bh_j32' of hand.urdf is driven by no DOF"):
        load_hand(side)


# ---------------------------------------------------------------- summary


def test_run_check_hand_writes_summary_with_absolute_urdf(tmp_path, barrett):
    out = tmp_path / "results" / "hands" / "barrett" / "hand.json"
    summary = run_check_hand(HANDS_DIR / "barrett" / "hand.yaml", out)
    on_disk = json.loads(out.read_text())
    assert on_disk == json.loads(json.dumps(summary))
    assert Path(on_disk["urdf"]).is_absolute() and Path(on_disk["urdf"]).is_file()
    assert [j["name"] for j in on_disk["joints"]] == barrett.joint_names
    np.testing.assert_allclose(on_disk["coupling"]["C"], barrett.C)
    assert on_disk["total_mass"] == pytest.approx(1.2)
    assert sorted(on_disk["pybullet_joint_index"]) == sorted(barrett.joint_names)
    assert {d["name"]: d["role"] for d in on_disk["dofs"]}["spread"] == "preshape"
    assert not list(out.parent.glob(".*.tmp"))  # atomic write left no temporary


def test_hand_summary_marks_contact_links_and_fixed_joints():
    m = load_hand(HANDS_DIR / "sdh" / "hand.yaml")
    s = hand_summary(m)
    assert s["fixed_joints"] == ["sdh_f3_fixed"]
    contact = {l["name"]: l["contact"] for l in s["links"]}
    assert contact["palm"] and contact["sdh_f3_dist"]
    assert s["fingers"]["f1"]["dofs"] == ["f1_prox", "f1_dist"]
    assert s["closing"]["strategy"] == "tactile_stop"
