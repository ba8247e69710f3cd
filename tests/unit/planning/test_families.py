"""Grasp families (graspqm.planning.families): the pair test, the opposition of the open hand, the rolls and the
free half-space, checked by hand; and what each family's candidates are (docs/candidates.md)."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from graspqm.errors import InputError
from graspqm.hands import load_hand
from graspqm.objects import ObjectModel, load_mesh, prepare_object
from graspqm.planning.candidates import CandidateSampler, sample_candidates
from graspqm.planning.families import (FAMILIES, aligning_roll, antipodal_pairs, downward_cone, free_directions,
                                      is_power_grasp, opposition, palm_rotations, wrap_opposition_deg)
from graspqm.planning.sampler_params import SamplerParams
from graspqm.realised import antipodal_angle

ROOT = Path(__file__).resolve().parents[3]
HANDS = ROOT / "config" / "hands"


def _object(mesh, name, poses=2) -> ObjectModel:
    mesh, props = prepare_object(f"{name}.obj", name=name, mesh=mesh, max_stable_poses=poses)
    return ObjectModel(mesh=mesh, properties=props, convex_path=Path("unused"))


@pytest.fixture(scope="module")
def hands():
    return {h: load_hand(HANDS / h / "hand.yaml") for h in ("barrett", "sdh", "parallel_jaw")}


@pytest.fixture(scope="module")
def bottle():
    return _object(load_mesh(ROOT / "resources" / "objects" / "bottle_050.obj"), "bottle_050")


def test_a_box_face_pairs_with_the_opposite_face_and_a_sharp_wedge_does_not():
    box = trimesh.creation.box(extents=(0.06, 0.04, 0.02))
    p = np.array([[0.03, 0.005, 0.002], [0.03, -0.01, -0.004]])
    other, ok = antipodal_pairs(box, p, np.tile([1.0, 0, 0], (2, 1)), mu=0.5)
    assert ok.all()
    np.testing.assert_allclose(other, [[-0.03, 0.005, 0.002], [-0.03, -0.01, -0.004]], atol=1e-9)
    # a wedge whose two faces meet at 80 deg: the normals are 100 deg apart, the line between two points
    # facing each other misses each cone (half-angle atan 0.5 = 26.6 deg) by far
    half = math.radians(40.0)
    wedge = trimesh.creation.extrude_polygon(
        __import__("shapely.geometry", fromlist=["Polygon"]).Polygon(
            [(0, 0), (0.05 * math.cos(half), 0.05 * math.sin(half)), (0.05 * math.cos(half), -0.05 * math.sin(half))]),
        height=0.02)
    f = int(np.argmax(wedge.face_normals @ np.array([-math.sin(half), math.cos(half), 0.0])))
    q = wedge.triangles_center[f][None]
    other, ok = antipodal_pairs(wedge, q, wedge.face_normals[f][None], mu=0.5)
    assert np.isfinite(other).all() and not ok[0]
    # with friction large enough for the 50 deg each side the same pair holds
    assert antipodal_pairs(wedge, q, wedge.face_normals[f][None], mu=math.tan(math.radians(60)))[1][0]


def test_the_jaw_opposes_its_fingers_along_x_with_its_80_mm_opening(hands):
    s = CandidateSampler(hands["parallel_jaw"], _object(trimesh.creation.box(extents=(0.04, 0.04, 0.04)), "box"),
                         SamplerParams())
    opp = s.context.opposition
    open_row = int(np.argmin(s.pre_combos[:, -1]))
    assert abs(abs(opp.axis[open_row] @ [1.0, 0.0, 0.0]) - 1.0) < 1e-9
    assert opp.gap[open_row] == pytest.approx(0.080, abs=1e-6)  # inner faces at +-40 mm
    assert opp.pad[open_row] == pytest.approx(0.054 - 0.1 * 0.054, abs=1e-6)
    # aperture 0.5 closes half the stroke: a 40 mm opening
    half = int(np.argmax(s.pre_combos[:, -1]))
    assert opp.gap[half] == pytest.approx(0.040, abs=1e-6)


def test_three_fingers_at_120_degrees_have_no_opposition_and_two_against_one_do():
    tip = np.array([[0.0, 0.0, 0.1], [0.0, 0.0, 0.12], [0.005, 0.0, 0.1]])

    def at(angle, r):
        c = np.array([r * math.cos(angle), r * math.sin(angle), 0.0])
        return tip + c, tip + 0.9 * c  # closing moves each tip toward the axis
    star = [at(k * 2 * math.pi / 3, 0.05) for k in range(3)]
    axis, gap, _ = opposition([t for t, _ in star], [m for _, m in star], np.array([0.0, 0.0, 1.0]))
    assert np.isnan(axis).all() and gap == 0.0
    two_one = [at(math.radians(160), 0.05), at(math.radians(200), 0.05), at(0.0, 0.05)]
    axis, gap, pad = opposition([t for t, _ in two_one], [m for _, m in two_one], np.array([0.0, 0.0, 1.0]))
    assert abs(abs(axis[0]) - 1.0) < 0.05
    assert 0.05 < gap < 0.1 and pad == pytest.approx(0.12 - 0.1 * 0.02)


def test_the_aligning_roll_turns_the_palm_axis_onto_the_target():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(50, 3))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    target = rng.normal(size=(50, 3))
    for hand_axis in (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])):
        palm_axis = np.tile(np.cross(hand_axis, [0.3, 0.4, 0.5]), (50, 1))
        palm_axis /= np.linalg.norm(palm_axis, axis=1, keepdims=True)
        R = palm_rotations(a, aligning_roll(a, palm_axis, target, hand_axis), hand_axis)
        got = np.einsum("bij,bj->bi", R, palm_axis)
        want = target - np.sum(target * a, axis=1, keepdims=True) * a
        want /= np.linalg.norm(want, axis=1, keepdims=True)
        np.testing.assert_allclose(got, want, atol=1e-9)


def test_free_directions_never_rise_against_the_table_and_fill_the_half_space():
    up = np.tile(np.array([0.0, 0.6, 0.8]), (4000, 1))
    d = free_directions(np.random.default_rng(1), up)
    h = d @ up[0]
    assert (h <= 1e-12).all()
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    # uniform on the half-sphere: the height is uniform in [-1, 0]
    assert abs(np.mean(h) + 0.5) < 0.03


def test_each_family_gives_the_grasps_it_promises(hands, bottle):
    df, summary = sample_candidates(hands["barrett"], bottle, 60, seed=11, max_attempts=2000)
    assert set(df["family"]) == set(FAMILIES)
    power = df[df["family"] == "power"]
    assert all("palm" in list(links) for links in power["contact_links"])  # power: the palm takes part
    finger = {ln: f for f, spec in hands["barrett"].fingers.items() for ln in spec.links}
    assert all(len({finger[ln] for ln in links if ln in finger}) >= 2 for links in power["contact_links"])
    precision = df[df["family"] == "precision"]
    assert not any("palm" in list(links) for links in precision["contact_links"])  # backed off >= 2 mm
    # per-family rows add up to the totals, attempts and every reason
    tot = summary[summary["family"] == "all"].set_index("reason")["count"]
    per = summary[~summary["family"].isin(["all"])].groupby("reason")["count"].sum()
    for reason, n in per.items():
        assert n == tot[reason], reason
    assert tot["accepted"] == len(df)


def test_the_jaws_antipodal_candidates_are_antipodal(hands, bottle):
    df, _ = sample_candidates(hands["parallel_jaw"], bottle, 40, seed=5, max_attempts=2000,
                              families={"antipodal": 1.0})
    assert len(df) == 40 and (df["family"] == "antipodal").all()
    angles = [antipodal_angle(p, n, k) for p, n, k in zip(df.contact_points, df.contact_normals, df.n_contacts)]
    assert np.nanmedian(angles) <= math.degrees(math.atan(0.5))


def test_a_family_the_config_asks_of_a_hand_that_cannot_do_it_is_refused(hands, bottle, tmp_path):
    with pytest.raises(InputError) as err:
        CandidateSampler(hands["barrett"], bottle, SamplerParams(families={"pinch": 1.0}))
    assert err.value.key == "candidates.families.pinch"
    # a one-finger gripper: no antipodal family
    (tmp_path / "g.urdf").write_text(textwrap.dedent("""\
        <?xml version="1.0"?>
        <robot name="g">
          <link name="base"><collision><geometry><box size="0.08 0.04 0.02"/></geometry></collision></link>
          <link name="f"><collision><origin xyz="0 0 0.02"/><geometry><box size="0.01 0.02 0.04"/></geometry></collision></link>
          <joint name="j" type="prismatic"><parent link="base"/><child link="f"/><axis xyz="1 0 0"/>
            <limit lower="0" upper="0.04" effort="20" velocity="0.1"/></joint>
        </robot>"""))
    (tmp_path / "g.yaml").write_text(textwrap.dedent("""\
        name: g
        urdf: g.urdf
        palm_link: base
        closing: {strategy: parallel_jaw}
        dofs: {grip: {role: close, joints: {j: [1.0, 0.0]}, open_mm: 40, close_direction: -1, max_effort: 20}}
        fingers: {f: {dof: grip, joints: [j], links: [f]}}
        contact_links: [base, f]
        families: {antipodal: {share: 1.0}}
        """))
    with pytest.raises(InputError) as err:
        load_hand(tmp_path / "g.yaml")
    assert err.value.key == "families.antipodal" and Path(err.value.path).name == "g.yaml"
    assert "two opposed fingers" in str(err.value)


def test_a_real_scan_from_pybullet_data_gets_candidates_of_every_family(hands):
    """The Stanford bunny pybullet ships (a real scan, file units ~2): scaled to 12 cm."""
    pybullet_data = pytest.importorskip("pybullet_data")
    mesh = load_mesh(Path(pybullet_data.getDataPath()) / "bunny.obj")
    mesh.apply_scale(0.06)
    bunny = _object(mesh, "bunny")
    # power drawn most: a jaw that wraps the bunny (palm and both jaws touching) is rare, 1 in about 450
    df, summary = sample_candidates(hands["parallel_jaw"], bunny, 30, seed=2, max_attempts=3000,
                                    families={"power": 0.6, "precision": 0.2, "antipodal": 0.2})
    assert len(df) == 30
    assert set(df["family"]) == set(FAMILIES)
    s = summary[summary["family"] == "all"].set_index("reason")["count"]
    assert s["accepted"] == 30 and s["attempts"] <= 3000
    # every family's draws come from the table's free side: the open hand clears the table in a pose
    assert df["n_feasible"].min() >= 1
    assert all("palm" in list(links) for links in df.loc[df["family"] == "power", "contact_links"])


def test_the_downward_cone_keeps_its_spread_and_is_the_free_half_space_at_90_degrees():
    up = np.tile(np.array([0.0, 0.6, 0.8]), (4000, 1))
    d = downward_cone(np.random.default_rng(3), up, 30.0)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    cos = -(d @ up[0])
    assert cos.min() >= math.cos(math.radians(30.0)) - 1e-12
    # uniform in solid angle: the cosine is uniform in [cos 30, 1]
    assert abs(cos.mean() - (1.0 + math.cos(math.radians(30.0))) / 2.0) < 0.005
    np.testing.assert_array_equal(downward_cone(np.random.default_rng(4), up, 90.0),
                                  free_directions(np.random.default_rng(4), up))


def test_the_sdhs_power_grasps_open_flat_and_touch_its_knuckle_plane(hands, bottle):
    sdh = hands["sdh"]
    assert sdh.palm_side_links == ("palm", "sdh_f1_base", "sdh_f2_base", "sdh_f3_base")
    df, _ = sample_candidates(sdh, bottle, 20, seed=3, max_attempts=1500, families={"power": 1.0},
                              power_approach_spread_deg=30.0)
    assert len(df) == 20 and (df["family"] == "power").all()
    assert all(set(links) & set(sdh.palm_side_links) for links in df["contact_links"])
    # and the fingers wrap: at least two of them touch
    finger = {ln: f for f, spec in sdh.fingers.items() for ln in spec.links}
    assert all(len({finger[ln] for ln in links if ln in finger}) >= 2 for links in df["contact_links"])
    prox = [sdh.joint_names.index(f"sdh_f{i}_prox_j") for i in (1, 2, 3)]
    np.testing.assert_allclose(np.stack(df["q_open"].to_numpy())[:, prox], -math.pi / 2, atol=1e-9)


def test_a_power_grasp_has_the_palm_side_two_fingers_and_their_opposition():
    down = np.array([0.0, 0.0, -1.0])
    finger_of = {"f1_prox": "f1", "f1_dist": "f1", "f2_dist": "f2", "f3_dist": "f3"}
    palm = {"palm", "f1_base"}
    # palm pushing down the approach, two fingers squeezing across it from opposite sides
    n = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    links = ["palm", "f1_dist", "f2_dist"]
    assert is_power_grasp(n, links, finger_of, palm, down, 2, 120.0)
    assert not is_power_grasp(n, ["f3_dist", "f1_dist", "f2_dist"], finger_of, palm, down, 2, 120.0)  # no palm side
    assert is_power_grasp(n, ["f1_base", "f1_dist", "f2_dist"], finger_of, palm, down, 2, 120.0)  # a palm-side base
    assert not is_power_grasp(n, ["palm", "f1_prox", "f1_dist"], finger_of, palm, down, 2, 120.0)  # one finger
    assert not is_power_grasp(n, links, finger_of, palm, down, 3, 120.0)  # three fingers asked
    # the fingers at right angles: too little opposition at 120 deg, enough at 0 (the check off) or 90
    n90 = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    assert not is_power_grasp(n90, links, finger_of, palm, down, 2, 120.0)
    assert is_power_grasp(n90, links, finger_of, palm, down, 2, 90.0)
    assert is_power_grasp(n90, links, finger_of, palm, down, 2, 0.0)


def test_the_wrap_opposition_is_the_widest_angle_between_fingers_seen_along_the_approach():
    down = np.array([0.0, 0.0, -1.0])
    # two fingers squeezing a cylinder from opposite sides: 180 deg, whatever the normals' tilt along the approach
    n = np.array([[1.0, 0.0, 0.3], [-1.0, 0.0, -0.5]])
    assert wrap_opposition_deg(n, ["f1", "f2"], down) == pytest.approx(180.0)
    # at right angles: 90; the widest pair counts
    n = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-0.5, math.sqrt(3) / 2, 0.0]])
    assert wrap_opposition_deg(n[:2], ["f1", "f2"], down) == pytest.approx(90.0)
    assert wrap_opposition_deg(n, ["f1", "f2", "f3"], down) == pytest.approx(120.0)
    # the two links of one finger oppose nothing, and neither does the palm (None) or a normal along the approach
    n = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
    assert wrap_opposition_deg(n[:2], ["f1", "f1"], down) == -1.0
    assert wrap_opposition_deg(n[:2], ["f1", None], down) == -1.0
    assert wrap_opposition_deg(n[[0, 2]], ["f1", "f2"], down) == -1.0
    assert wrap_opposition_deg(n, ["f1", "f1", "f2", None], down) == -1.0
    assert wrap_opposition_deg(n, ["f1", "f2", "f2", None], down) == pytest.approx(180.0)
    # seen along another approach the same normals oppose less: along y, (1, 1, 0) and (-1, 1, 1) -> x vs (-1, 0, 1)
    n = np.array([[1.0, 1.0, 0.0], [-1.0, 1.0, 1.0]])
    assert wrap_opposition_deg(n, ["f1", "f2"], np.array([0.0, 1.0, 0.0])) == pytest.approx(135.0)


def test_power_candidates_need_fingers_that_oppose_across_the_approach(hands, bottle):
    """Without the opposition rule the SDH's power family on the bottle keeps wraps whose fingers touch
    one side only; with it every power candidate has two fingers at least power_opposition_deg apart."""
    sdh = hands["sdh"]
    finger = {ln: f for f, spec in sdh.fingers.items() for ln in spec.links}
    axis = np.asarray(sdh.approach_axis)

    def widest(df):
        out = []
        for _, r in df.iterrows():
            R = Rotation.from_quat([r.qx, r.qy, r.qz, r.qw]).as_matrix()
            out.append(wrap_opposition_deg(np.reshape(r.contact_normals, (-1, 3)),
                                           [finger.get(ln) for ln in r.contact_links], R @ axis))
        return np.array(out)

    kw = dict(seed=3, max_attempts=1500, families={"power": 1.0}, power_approach_spread_deg=30.0)
    loose, _ = sample_candidates(sdh, bottle, 30, power_opposition_deg=0.0, **kw)
    strict, summary = sample_candidates(sdh, bottle, 30, **kw)
    assert (widest(loose) < 120.0).any()
    assert len(strict) == 30 and (widest(strict) >= 120.0).all()
    assert summary.set_index(["family", "reason"]).loc[("power", "family_not_met"), "count"] > 0


def test_a_family_that_finds_nothing_is_retired_counted_and_warned(hands, caplog):
    """The SDH's power family on a tray wider than its palm: its splayed fingers touch first, so no power
    grasp has the palm's contact; after ``retire_after`` attempts it is drawn no more."""
    tray = _object(trimesh.creation.box((0.30, 0.30, 0.03)), "tray", poses=1)
    kw = dict(seed=1, max_attempts=1500, families={"power": 0.5, "precision": 0.5}, power_approach_spread_deg=30.0)
    df, summary = sample_candidates(hands["sdh"], tray, 60, retire_after=40, **kw)
    s = summary.set_index(["family", "reason"])["count"]
    assert len(df) == 60 and (df["family"] == "precision").all()
    assert s["power", "accepted"] == 0 and s["power", "retired"] == 1 and s["precision", "retired"] == 0
    assert s["all", "retired"] == 1
    assert "power family found no candidate in its first" in caplog.text
    # never drawn again once retired: without retiring it takes about half of the attempts
    _, never = sample_candidates(hands["sdh"], tray, 60, retire_after=0, **kw)
    n = never.set_index(["family", "reason"])["count"]
    assert n["power", "retired"] == 0 and n["power", "attempts"] > 0.4 * n["all", "attempts"]
    assert 40 <= s["power", "attempts"] < 0.5 * n["power", "attempts"]
