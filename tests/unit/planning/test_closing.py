"""graspqm.planning.closing: each strategy's stopping rule, checked on hand-placed objects."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from graspqm.errors import InputError
from graspqm.geometry import hand_geometry
from graspqm.hands import load_hand
from graspqm.kinematics import fk
from graspqm.objects import ObjectModel, prepare_object
from graspqm.planning.candidates import CandidateSampler
from graspqm.planning.closing import make_strategy
from graspqm.planning.closing_rule import Breakaway, ParallelJaw, TactileStop
from graspqm.planning.sampler_params import SamplerParams
from graspqm.simulation.controller import make_controller
from graspqm.transforms import inverse_pose

HANDS = Path(__file__).resolve().parents[3] / "config" / "hands"


def _object(mesh: trimesh.Trimesh, name: str) -> ObjectModel:
    mesh, props = prepare_object(f"{name}.obj", name=name, mesh=mesh, max_stable_poses=2)
    return ObjectModel(mesh=mesh, properties=props, convex_path=Path("unused"))


def _pose(R, x):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, x
    return T


# palm x -> object z (a cylinder's axis), palm y -> object x, palm z (approach) -> object y
_SIDEWAYS = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


@pytest.fixture(scope="module")
def barrett():
    return load_hand(HANDS / "barrett" / "hand.yaml")


@pytest.fixture(scope="module")
def sdh():
    return load_hand(HANDS / "sdh" / "hand.yaml")


def _close(hand, mesh, T_op, pre):
    s = CandidateSampler(hand, _object(mesh, "thing"), SamplerParams())
    q0 = s.q_open(np.atleast_2d(pre))
    res = s.strategy.close(q0, inverse_pose(T_op[None]), s.collider)
    return s, q0, res


def test_strategy_is_chosen_by_the_sidecar_name(barrett, sdh):
    pj = load_hand(HANDS / "parallel_jaw" / "hand.yaml")
    for hand, cls in ((barrett, Breakaway), (sdh, TactileStop), (pj, ParallelJaw)):
        st = make_strategy(hand, hand_geometry(hand))
        assert type(st.rule) is cls and st.name == cls.name
    fake = SimpleNamespace(closing=SimpleNamespace(strategy="squeeze"), sidecar_path="hand.yaml")
    with pytest.raises(InputError, match="squeeze"):
        make_strategy(fake, {})


def test_breakaway_locks_the_proximal_on_contact_and_the_distal_goes_on(barrett):
    # A flat bar on the palm, as wide as the proximal links' inner faces at 90 deg: the proximal
    # links hit its sides first, then the distal links go on alone (to their limit: nothing above).
    bar = trimesh.creation.box(extents=(0.2, 0.08, 0.04))
    T_op = _pose(np.eye(3), [0.0, 0.0, -0.022])
    s, q0, res = _close(barrett, bar, T_op, [0.0])
    names = barrett.joint_names
    for f, (jp, jd) in {"f1": ("bh_j12", "bh_j13"), "f3": ("bh_j32", "bh_j33")}.items():
        qp, qd = res.q[0, names.index(jp)], res.q[0, names.index(jd)]
        k = s.strategy.link_order.index(f"bh_{f}_prox")
        assert res.touched[0, k], f"{f} proximal should touch"
        assert 0.05 < qp < 1.5
        # the distal moved beyond where the coupling alone would have put it
        assert qd > qp / 3 + 0.733038 + 0.05


def test_tactile_stop_stops_a_touching_link_while_the_next_joint_goes_on(sdh):
    cyl = trimesh.creation.cylinder(radius=0.02, height=0.2, sections=64)
    # finger plane of the SDH thumb is x-z; put a cylinder (axis along palm y) inside the cage
    R = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # palm x->obj y, y->obj z, z->obj x
    T_op = _pose(R, [-0.07, 0.0, 0.0])
    s, q0, res = _close(sdh, cyl, T_op, [0.0])
    names = sdh.joint_names
    qp, qd = res.q[0, names.index("sdh_f3_prox_j")], res.q[0, names.index("sdh_f3_dist_j")]
    k = s.strategy.link_order.index("sdh_f3_prox")
    assert res.touched[0, k]
    assert qd > qp + 0.05  # both started at 0 at the same speed; the distal kept going


def test_parallel_jaw_pads_each_stop_at_the_object(tmp_path):
    pj = load_hand(HANDS / "parallel_jaw" / "hand.yaml")
    box = trimesh.creation.box(extents=(0.03, 0.05, 0.06))
    T_op = _pose(np.eye(3), [0.005, 0.0, -0.05])  # off-centre: the pads stop at different openings
    s, q0, res = _close(pj, box, T_op, np.zeros(0))
    fr = fk(pj, res.q)
    s.collider.set_pose(inverse_pose(T_op))
    for ln in ("pj_finger_right", "pj_finger_left"):
        s.geometry[ln].set_transform(fr[ln][0])
        prox = s.collider.distance(s.geometry[ln])
        assert not prox.colliding and prox.distance <= s.params.touch_tol
    q_r, q_l = res.q[0, pj.joint_names.index("pj_j_right")], res.q[0, pj.joint_names.index("pj_j_left")]
    assert q_r == pytest.approx(0.015 - 0.005, abs=1e-3) and q_l == pytest.approx(0.015 + 0.005, abs=1e-3)


def test_a_finger_that_meets_nothing_closes_to_its_limit(barrett):
    far = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    T_op = _pose(np.eye(3), [0.0, 0.0, -0.5])  # object 0.5 m in front of the palm
    s, q0, res = _close(barrett, far, T_op, [0.0])
    upper = barrett.limits[barrett.joint_names.index("bh_j12"), 1]
    assert res.q[0, barrett.joint_names.index("bh_j12")] == pytest.approx(upper)
    assert not res.touched.any()


# ---------------------------------------------------------------- what the closing can reach


@pytest.mark.parametrize("hand_name", ["barrett", "sdh", "parallel_jaw"])
def test_links_that_touch_while_closing_are_always_reachable(hand_name):
    """The sweep test is an upper bound: over many random placements around a cylinder,
    every link the closing makes touch is marked reachable (and some are not)."""
    hand = load_hand(HANDS / hand_name / "hand.yaml")
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.12, sections=48)
    s = CandidateSampler(hand, _object(cyl, "cyl"), SamplerParams())
    rng = np.random.default_rng(3)
    n = 60
    from scipy.spatial.transform import Rotation

    R = Rotation.random(n, random_state=rng).as_matrix()
    # the palm 6-14 cm from the axis, facing it: placements that touch, graze and miss
    T_op = np.stack([_pose(R[k], -(0.06 + 0.08 * rng.random()) * (R[k] @ hand.approach_axis)) for k in range(n)])
    pre = np.column_stack([g[rng.integers(len(g), size=n)] for g in s.pre_grids])
    q0 = s.q_open(pre)
    T_po = inverse_pose(T_op)
    reach = s.strategy.reachable(q0, T_po, s.collider, 1e-3)
    res = s.strategy.close(q0, T_po, s.collider)
    assert res.touched.any(), "no placement touched: the test would prove nothing"
    assert not reach.all(), "every link reachable everywhere: the test would prove nothing"
    missed = res.touched & ~reach
    assert not missed.any(), [s.strategy.link_order[j] for j in np.flatnonzero(missed.any(axis=0))]


def test_parallel_jaw_sweep_reaches_a_box_between_the_pads_and_not_one_beyond_them():
    jaw = load_hand(HANDS / "parallel_jaw" / "hand.yaml")
    box = trimesh.creation.box(extents=(0.03, 0.03, 0.03))
    s = CandidateSampler(jaw, _object(box, "box"), SamplerParams())
    q0 = s.q_open(np.zeros((1, len(s.pre_dofs))))
    axis = np.asarray(jaw.approach_axis)
    between = _pose(np.eye(3), -0.045 * axis)  # palm 4.5 cm back: the box between the pads
    beyond = _pose(np.eye(3), -0.30 * axis)  # 30 cm back: nothing can reach it
    reach = s.strategy.reachable(np.repeat(q0, 2, axis=0), inverse_pose(np.stack([between, beyond])), s.collider, 1e-3)
    assert reach[0].sum() == 2
    assert not reach[1].any()


@pytest.mark.parametrize("hand, strategy, key", [
    ("parallel_jaw", "breakaway", "fingers."),         # one joint per finger: nothing to break away
    ("barrett", "tactile_stop", "dofs.f1_flex.joints"),  # one motor drives two joints of a finger
    ("sdh", "parallel_jaw", "fingers.f1.joints"),       # revolute joints are no jaw
])
def test_a_strategy_the_joints_cannot_carry_out_stops_at_the_hand_check(tmp_path, hand, strategy, key):
    import shutil

    import yaml

    shutil.copytree(HANDS / hand, tmp_path / hand)
    sidecar = tmp_path / hand / "hand.yaml"
    data = yaml.safe_load(sidecar.read_text())
    data["closing"]["strategy"] = strategy
    sidecar.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError) as err:
        load_hand(sidecar)
    assert err.value.key.startswith(key) and str(sidecar) in str(err.value)
    assert strategy in str(err.value)


def test_planner_and_physics_follow_one_rule_object(barrett):
    planner = make_strategy(barrett, hand_geometry(barrett))
    physics = make_controller(barrett, np.asarray(barrett.efforts))
    assert type(planner.rule) is type(physics.rule) is Breakaway
    for f_plan, f_phys in zip(planner.rule.fingers, physics.rule.fingers):
        np.testing.assert_array_equal(f_plan.rates, f_phys.rates)
        np.testing.assert_array_equal(f_plan.moves, f_phys.moves)


# ---------------------------------------------------------------- a touch stops the joints that press it


def test_pressing_joints_is_the_sign_of_the_inward_velocity():
    from graspqm.planning.closing_rule import pressing_joints

    n = np.array([0.0, 0.0, 2.0])  # into the object (need not be unit)
    v = np.array([[0.0, 0.0, 1.0],     # straight in
                  [1.0, 0.0, 0.01],    # nearly along the surface, a little in
                  [1.0, 0.0, 0.0],     # along the surface: no resistance there
                  [0.0, 1.0, -0.5],    # out of the object
                  [0.0, 0.0, 0.0]])    # the joint does not move the point
    np.testing.assert_array_equal(pressing_joints(v, n), [True, True, False, False, False])


def test_a_touch_stops_only_the_joints_that_press_it(barrett, sdh):
    br = Breakaway(barrett)
    act = np.array([True, True])
    k_dist = br.fingers[0].links.index("bh_f1_dist")
    # distal touch that the distal's own turn presses: the motor stalls, both stop
    np.testing.assert_array_equal(br.touch(0, k_dist, act, np.array([True, True])), [False, False])
    # a grazing fingertip: the clutch breaks away (proximal stops), the distal curls on
    np.testing.assert_array_equal(br.touch(0, k_dist, act, np.array([True, False])), [False, True])
    np.testing.assert_array_equal(br.touch(0, k_dist, act, np.array([False, False])), [False, True])
    np.testing.assert_array_equal(br.touch(0, k_dist, act), [False, False])  # not known: both stop
    ts = TactileStop(sdh)
    f = ts.fingers[0]
    k_tip = len(f.links) - 1
    both = np.ones(len(f.q_index), dtype=bool)
    # the tip touches where only the tip joint presses: the joints before it go on
    pressing = np.zeros(len(f.q_index), dtype=bool)
    pressing[-1] = True
    out = ts.touch(0, k_tip, both, pressing)
    assert not out[-1] and out[:-1].all()
    assert not ts.touch(0, k_tip, both)[f.moves[k_tip]].any()


def _inward_press(hand, s, q, link, T_op):
    """(distance, cosine of the link's own joint's velocity at its nearest point with the inward normal)."""
    from graspqm.kinematics import joint_jacobian

    fr = fk(hand, q[None])
    s.collider.set_pose(inverse_pose(T_op))
    geo = s.geometry[link]
    geo.set_transform(fr[link][0])
    prox = s.collider.distance(geo)
    n = (prox.point - prox.link_point) / max(prox.distance, 1e-12)
    j = hand.joint_names.index(next(jn for jn in hand.joint_names if hand.joint(jn).child == link))
    rule = s.strategy.rule
    rate = next(fl.rates[list(fl.q_index).index(j)] for fl in rule.fingers if j in fl.q_index)
    v = joint_jacobian(hand, q[None], link, prox.link_point[None])[0][:, j] * rate
    return prox.distance, float(v @ n) / max(float(np.linalg.norm(v)), 1e-12)


class _EveryTouchStops(Breakaway):
    """The rule before the press test: any touch stopped every joint moving the link."""

    def touch(self, f, k, active, pressing=None):
        return super().touch(f, k, active, None)


def _distal_presses(barrett, rule=None):
    """Cosines of each Barrett distal's own turn against the inward normal where it ends
    touching short of its limit, over 48 placements of a square bar across the palm (offsets
    across and along the approach, turns about it)."""
    bar = trimesh.creation.box(extents=(0.05, 0.05, 0.3))
    s = CandidateSampler(barrett, _object(bar, "bar"), SamplerParams())
    if rule is not None:
        s.strategy = make_strategy(barrett, s.geometry, rule=rule)
    names = barrett.joint_names
    cosines = []
    for dx in (-0.04, -0.02, 0.0, 0.02):
        for dz in (0.06, 0.09, 0.12):
            for turn in (0.0, 0.6, 1.2, 1.8):
                c, sn = np.cos(turn), np.sin(turn)
                # the bar's axis (object z) along palm x turned about the approach, its centre dx
                # across and dz ahead of the palm
                R_po = np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1.0]]) @ np.array(
                    [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
                T_op = inverse_pose(_pose(R_po, [dx, 0.0, dz])[None])[0]
                res = s.strategy.close(s.q_open(np.atleast_2d([0.0])), inverse_pose(T_op[None]), s.collider)
                q = res.q[0]
                for f in ("f1", "f2", "f3"):
                    jd = names.index(next(jn for jn in names if barrett.joint(jn).child == f"bh_{f}_dist"))
                    d, cos = _inward_press(barrett, s, q, f"bh_{f}_dist", T_op)
                    if 0 < d <= s.strategy.tol and q[jd] < barrett.limits[jd, 1] - 1e-6:
                        cosines.append(cos)
    return np.array(cosines)


def test_no_barrett_distal_stops_at_a_contact_its_own_turn_moves_out_of(barrett):
    # Wherever a distal link ends touching short of its limit, its own joint's turn presses the
    # touching point into the object (tangent within 3 deg: the final nearest point on a flat
    # face may be another point of the patch than the one the touch saw). Under the rule before,
    # a fingertip that grazed an edge stopped there, and in the physics slid off in the hold.
    now = _distal_presses(barrett)
    before = _distal_presses(barrett, _EveryTouchStops(barrett))
    assert len(now) >= 50 and len(before) >= 50
    assert now.min() > -0.05, now.min()
    assert before.min() < -0.05  # the test tells the two rules apart
