"""Physics executions: real pybullet runs of a parallel jaw on a 5 cm box.

The holds and lifts are shortened through the protocol (the outcomes these tests pin
do not depend on the 3 s hold); everything else is the default protocol.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from graspqm.errors import InputError
from graspqm.hands import load_hand
from graspqm.objects import load_object
from graspqm.simulation import (
    EXECUTION_COLUMNS,
    Protocol,
    Trial,
    World,
    clear_travel,
    execute,
    gather,
    make_controller,
    run_shard,
    shard_candidates,
)
from graspqm.simulation.shard import TIMING_COLUMNS
from graspqm.stages.objects import run_prepare_object

REPO = Path(__file__).resolve().parents[3]
SIDE = 0.05  # m, the box's edge
LIGHT, HEAVY = 0.1, 2.0  # kg
#: short lift and hold: enough to tell held from dropped
FAST = {"hold_seconds": 0.5, "lift_height": 0.06, "lift_speed": 0.2}
#: One draw per (stable pose, variant), no redraws, one tilt (0 deg): the shards these tests pin. The
#: defaults (the schema's study) draw on to 8 votes, up to 48 draws, over tilts 0, 45, 90. Merged with
#: a test's own keys: ``{**ONE_DRAW, "pose_noise": {**ONE_DRAW["pose_noise"], ...}, ...}``.
ONE_DRAW = {"pose_noise": {"samples": 1}, "min_votes": 1, "max_draws": 0, "gravity_tilts_deg": [0]}


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    """A 5 cm cube prepared by the objects stage, light and heavy."""
    d = tmp_path_factory.mktemp("box")
    trimesh.creation.box((SIDE, SIDE, SIDE)).export(d / "box.obj")
    run_prepare_object(d / "box.obj", d / "out", name="box", variants={"light": {"mass": LIGHT}, "heavy": {"mass": HEAVY}},
                       friction=0.5)
    return load_object(d / "out")


@pytest.fixture(scope="module")
def l_shape(tmp_path_factory):
    """An L of two boxes: non-convex, so coacd makes a compound of two parts (several contact manifolds)."""
    d = tmp_path_factory.mktemp("l_shape")
    a = trimesh.creation.box((0.06, 0.03, 0.03))
    b = trimesh.creation.box((0.03, 0.03, 0.06))
    b.apply_translation((-0.015, 0.0, 0.015))
    a.union(b).export(d / "l.obj")
    run_prepare_object(d / "l.obj", d / "out", name="l_shape", variants={"light": {"mass": LIGHT}}, max_stable_poses=1)
    return load_object(d / "out")


@pytest.fixture(scope="module")
def jaw():
    return load_hand(REPO / "config/hands/parallel_jaw/hand.yaml")


def palm_pose(obj, height, x=0.0, tilt_deg=0.0, pose_id=0):
    """Palm pose in the object frame: pointing down at the table frame point (x, 0, height), tilted about palm y."""
    T = np.asarray(obj.properties.stable_poses[pose_id].transform)
    P = np.eye(4)
    P[:3, :3] = (Rotation.from_euler("x", np.pi) * Rotation.from_euler("y", np.radians(tilt_deg))).as_matrix()
    P[:3, 3] = [x, 0.0, height]
    O = np.linalg.inv(T) @ P
    return O[:3, 3], Rotation.from_matrix(O[:3, :3]).as_quat()


#: the palm 4.5 cm above the box's centre: the pads (34-54 mm out) straddle its middle
CENTRED = dict(height=SIDE / 2 + 0.045)
#: tilted 40 deg: the low jaw meets the box's side, the high one passes over its top
ONE_FINGER = dict(height=0.10, x=-0.035, tilt_deg=40.0)


def trial(obj, variant="light", pose_id=0, **where):
    pos, quat = palm_pose(obj, pose_id=pose_id, **where)
    return Trial(pos, quat, 0.05, np.array([0.04, 0.04]), pose_id, variant, np.zeros(6), 0.5)


def candidates(obj, hand_name="parallel_jaw", n=3, feasible=None):
    """A candidates table of ``n`` centred grasps rolled about the approach axis."""
    rows = []
    n_poses = len(obj.properties.stable_poses)
    for k in range(n):
        pos, quat = palm_pose(obj, **CENTRED)
        roll = Rotation.from_euler("z", 0.1 * k)  # about the palm's approach axis
        quat = (Rotation.from_quat(quat) * roll).as_quat()
        rows.append(dict(grasp_id=f"{hand_name}:box:{k:05d}", candidate=k, hand=hand_name, object="box",
                         px=pos[0], py=pos[1], pz=pos[2], qx=quat[0], qy=quat[1], qz=quat[2], qw=quat[3],
                         standoff=0.05, q_open=[0.04, 0.04],
                         feasible=list(feasible if feasible is not None else [True] + [False] * (n_poses - 1))))
    return pd.DataFrame(rows)


def test_centred_parallel_jaw_grasp_on_light_box_is_stable(box, jaw):
    with World(box, jaw, Protocol.from_dict(FAST), ["light"]) as w:
        row = execute(w, trial(box, **CENTRED), 0.06)
    assert row["outcome"] == "stable", row
    assert row["failure_mode"] == ""
    assert row["contacts_at_lift"] == 2  # both pads hold it
    assert row["object_rise"] == pytest.approx(0.06, abs=0.005)


def test_grasp_touching_with_one_finger_only_is_not_stable(box, jaw):
    with World(box, jaw, Protocol.from_dict(FAST), ["light"]) as w:
        row = execute(w, trial(box, **ONE_FINGER), 0.06)
    assert row["outcome"] == "unstable", row
    assert row["failure_mode"] in ("slipped_during_lift", "not_lifted")
    assert row["contacts_at_lift"] <= 1
    assert row["object_rise"] < 0.01


def test_weak_grip_holds_light_variant_but_not_heavy(box, jaw):
    # 0.1 x the Franka's 70 N: 2 x 0.5 x 7 N of friction carries 0.1 kg, not 2 kg
    pr = Protocol.from_dict({**FAST, "grip_scale": 0.1})
    with World(box, jaw, pr, ["light", "heavy"]) as w:
        light = execute(w, trial(box, "light", **CENTRED), 0.06)
        heavy = execute(w, trial(box, "heavy", **CENTRED), 0.06)
    assert light["outcome"] == "stable", light
    assert heavy["outcome"] == "unstable", heavy
    assert heavy["failure_mode"] in ("slipped_during_lift", "not_lifted")


def test_a_lift_that_fails_is_not_lifted_with_or_without_early_exit(box, jaw):
    # 0.3 x 70 N per pad: 2 x 0.5 x 21 N of friction against 19.6 N of weight, so the pads slide
    # up the heavy box while the hand rises and lose it in the hold. The lift failed: not_lifted in
    # the lift, whether the trial stops there (early exit) or runs the hold (it once became
    # dropped_during_hold without early exit, and the two modes disagreed)
    rows = {}
    for early in (True, False):
        pr = Protocol.from_dict({**FAST, "grip_scale": 0.3, "early_exit": early})
        with World(box, jaw, pr, ["heavy"]) as w:
            rows[early] = execute(w, trial(box, "heavy", **CENTRED), 0.06)
    for early, row in rows.items():
        assert (row["outcome"], row["failure_mode"], row["failure_phase"]) == ("unstable", "not_lifted", "lift"), row
        assert row["object_rise"] < 0.03  # less than half the 6 cm lift
    assert rows[False]["last_phase"] == "hold" and rows[True]["last_phase"] == "lift"


def test_full_grip_holds_heavy_variant(box, jaw):
    with World(box, jaw, Protocol.from_dict(FAST), ["heavy"]) as w:
        row = execute(w, trial(box, "heavy", **CENTRED), 0.06)
    assert row["outcome"] == "stable", row


def test_hand_hitting_the_box_on_approach_is_excluded(box, jaw):
    # shifted 3.5 cm: the left jaw comes down on the box's top face
    with World(box, jaw, Protocol.from_dict(FAST), ["light"]) as w:
        row = execute(w, trial(box, height=CENTRED["height"], x=0.035), 0.06)
    assert (row["outcome"], row["failure_mode"], row["failure_phase"]) == ("excluded", "approach_collision", "approach")


def test_object_that_does_not_rest_in_its_pose_is_excluded(box, jaw):
    obj = copy.deepcopy(box)
    sp = obj.properties.stable_poses[0]
    # balanced on an edge: the box falls over while it settles
    tip = np.eye(4)
    tip[:3, :3] = Rotation.from_euler("x", 30, degrees=True).as_matrix()
    sp.transform = tip @ np.asarray(sp.transform)
    sp.transform[2, 3] += 0.01
    with World(obj, jaw, Protocol.from_dict(FAST), ["light"]) as w:
        row = execute(w, trial(obj, **CENTRED), 0.06)
    assert (row["outcome"], row["failure_mode"]) == ("excluded", "object_moved_before_grasp")
    assert row["steps"] == 0


def test_infeasible_pose_gives_excluded_execution_without_physics(box, jaw):
    n_poses = len(box.properties.stable_poses)
    cands = candidates(box, n=1, feasible=[False, True] + [False] * (n_poses - 2))
    df = run_shard(cands, box, jaw, ["light"], 0, 1, {**FAST, "early_exit": True}, ONE_DRAW, 3)
    assert len(df) == n_poses
    first = df[df["stable_pose"] == 0].iloc[0]
    assert (first["outcome"], first["failure_mode"], first["steps"]) == ("excluded", "infeasible_pose", 0)
    assert (df["failure_mode"] == "infeasible_pose").sum() == n_poses - 1
    ran = df[df["stable_pose"] == 1].iloc[0]
    assert ran["steps"] > 0 and ran["failure_mode"] != "infeasible_pose"  # the feasible pose ran physics


def test_shard_run_twice_gives_identical_rows(box, jaw):
    cands = candidates(box, n=4)
    pert = {**ONE_DRAW, "pose_noise": {**ONE_DRAW["pose_noise"], "samples": 2, "translation_m": 0.003}}
    args = (box, jaw, ["light", "heavy"], 1, 2, FAST, pert, 11)
    a = run_shard(cands, *args)
    b = run_shard(cands, *args)
    assert list(a.columns) == list(EXECUTION_COLUMNS)
    assert set(a["candidate"]) == {1, 3}  # candidate k goes to shard k mod n
    assert len(a) == 2 * len(box.properties.stable_poses) * 2 * 2
    pd.testing.assert_frame_equal(a.drop(columns=list(TIMING_COLUMNS)), b.drop(columns=list(TIMING_COLUMNS)))
    assert (a["outcome"] == "stable").any()


@pytest.mark.parametrize("rigid", [True, False], ids=["rigid object", "multibody object"])
def test_restore_and_reissue_give_bit_identical_trajectories(box, jaw, rigid):
    # a rigid body keeps its last world-frame inertia through restoreState: without World's
    # step at the restored orientation the repeat differed from the 16th digit on
    pr = Protocol.from_dict({**FAST, "rigid_object": rigid})
    with World(box, jaw, pr, ["light", "heavy"]) as w:
        for variant in ("light", "heavy"):
            w.rest(0, variant)  # settle first: settling is the shard's, not the trial's
        traces = []
        step = w.step

        def recording(n):
            step(n)
            traces[-1].append(w.object_state()[:2])

        w.step = recording
        order = [("light", 0.5), ("heavy", 0.3), ("light", 0.5)]  # the heavy trial in between changes every dynamics
        for variant, mu in order:
            traces.append([])
            t = trial(box, variant, **CENTRED)
            t.friction = mu
            execute(w, t, 0.06)
    assert len(traces[0]) > 100
    assert traces[0] == traces[2]  # exact equality of every pose, step after step
    assert traces[0] != traces[1]


def test_settling_a_pose_again_after_trials_gives_the_same_rest(box, jaw):
    with World(box, jaw, Protocol.from_dict(FAST), ["light", "heavy"]) as w:
        first = w.rest(0, "heavy")
        execute(w, trial(box, "light", **CENTRED), 0.06)
        execute(w, trial(box, "heavy", **ONE_FINGER), 0.06)
        w.rests.clear()
        again = w.rest(0, "heavy")
    assert (again.com_pos, again.com_orn) == (first.com_pos, first.com_orn)


@pytest.mark.parametrize("rigid", [True, False], ids=["rigid object", "multibody object"])
def test_a_trial_does_not_depend_on_the_trial_before_it(box, jaw, rigid):
    pr = Protocol.from_dict({**FAST, "rigid_object": rigid})

    def final_pose(before):
        with World(box, jaw, pr, ["light", "heavy"]) as w:
            for variant in ("light", "heavy"):
                w.rest(0, variant)
            for t in before:
                execute(w, t, 0.06)
            execute(w, trial(box, **CENTRED), 0.06)
            return w.object_state()

    alone = final_pose([])
    # before it: a trial stopped early on the approach, and one that ends with the fingers closed on air
    after = final_pose([trial(box, height=CENTRED["height"], x=0.035), trial(box, "heavy", **ONE_FINGER)])
    assert alone == after


def test_restore_clears_the_contact_manifolds_of_the_trial_before(l_shape, jaw):
    # restoreState keeps the last trial's cached contact points; a compound object shows it
    import pybullet as p

    assert l_shape.properties.convex["n_parts"] >= 2
    with World(l_shape, jaw, Protocol.from_dict(FAST), ["light"]) as w:
        rest = w.rest(0, "light")

        def contacts_after_restore():
            w.start_trial(rest, "light", 0.5)
            return [(c[1], c[2], c[3], c[4], c[9]) for c in p.getContactPoints(physicsClientId=w.client)]

        first = contacts_after_restore()
        execute(w, trial(l_shape, height=0.07), 0.06)  # ends with the L lifted off the table
        assert contacts_after_restore() == first


def test_early_exit_stops_a_dropped_trial_sooner_with_the_same_outcome(box, jaw):
    rows = {}
    for ee in (True, False):
        with World(box, jaw, Protocol.from_dict({**FAST, "early_exit": ee, "grip_scale": 0.1}), ["heavy"]) as w:
            rows[ee] = execute(w, trial(box, "heavy", **CENTRED), 0.06)
    assert rows[True]["outcome"] == rows[False]["outcome"] == "unstable"
    assert rows[True]["failure_mode"] == rows[False]["failure_mode"]
    assert rows[True]["steps"] < rows[False]["steps"]


def test_gather_names_missing_shards_and_candidates(box, jaw, tmp_path):
    cands = candidates(box, n=3)
    shards = [run_shard(cands, box, jaw, ["light"], k, 2, {**FAST, "early_exit": True}, ONE_DRAW, 1) for k in range(2)]
    for k, df in enumerate(shards):
        df.to_parquet(tmp_path / f"{k}-of-2.parquet")
    files = [tmp_path / f"{k}-of-2.parquet" for k in range(2)]
    out = gather(files, cands)
    assert out["candidate"].tolist() == sorted(out["candidate"].tolist())
    assert set(out["grasp_id"]) == set(cands["grasp_id"])
    with pytest.raises(InputError, match=r"shards \[1\] of 2 are missing"):
        gather(files[:1], cands)
    with pytest.raises(InputError, match="given twice"):
        gather([files[0], files[0]], cands)
    shards[1][shards[1]["candidate"] != 1].to_parquet(tmp_path / "1-of-2.parquet")
    with pytest.raises(InputError, match=r"shard 1 .*parallel_jaw:box:00001"):
        gather(files, cands)


def test_candidates_table_with_wrong_feasible_length_is_rejected(box, jaw):
    cands = candidates(box, n=1, feasible=[True])
    with pytest.raises(InputError, match="'feasible' has 1 entries"):
        run_shard(cands, box, jaw, ["light"], 0, 1, FAST, None, 1)


def test_shard_candidates_takes_candidate_mod_n():
    df = pd.DataFrame({"candidate": [4, 0, 3, 1, 2, 5]})
    assert shard_candidates(df, 1, 3)["candidate"].tolist() == [1, 4]
    with pytest.raises(InputError, match="shard"):
        shard_candidates(df, 3, 3)


def test_held_grasp_at_rest_ends_the_hold_early_with_the_same_outcome(box, jaw):
    """A firm grasp comes to rest in the palm frame: early exit stops the 3 s hold after
    about hold_settled_seconds, and the full hold agrees that it is stable."""
    rows, steps = {}, {}
    for ee in (True, False):
        pr = Protocol.from_dict({**FAST, "hold_seconds": 3.0, "early_exit": ee})
        with World(box, jaw, pr, ["light"]) as w:
            rows[ee] = execute(w, trial(box, **CENTRED), 0.06)
    assert rows[True]["outcome"] == rows[False]["outcome"] == "stable"
    hold_steps = pr.steps(3.0)
    saved = rows[False]["steps"] - rows[True]["steps"]
    # at least the 3 s hold minus the settle window and a second of coming to rest
    assert saved >= hold_steps - pr.steps(pr.hold_settled_seconds + 1.0), (saved, hold_steps)
    assert rows[True]["object_rise"] == pytest.approx(rows[False]["object_rise"], abs=5e-4)


def test_settle_window_longer_than_the_hold_never_exits_early(box, jaw):
    """The rest window must fit in the hold: with a longer one the hold runs to its end."""
    pr = Protocol.from_dict({**FAST, "early_exit": True, "hold_settled_seconds": 2 * FAST["hold_seconds"]})
    pr_off = Protocol.from_dict({**FAST, "early_exit": False})
    with World(box, jaw, pr, ["light"]) as w:
        on = execute(w, trial(box, **CENTRED), 0.06)
    with World(box, jaw, pr_off, ["light"]) as w:
        off = execute(w, trial(box, **CENTRED), 0.06)
    assert on["outcome"] == off["outcome"] == "stable"
    assert on["steps"] == off["steps"]


def test_protocol_reads_config_units_and_rejects_unknown_keys():
    pr = Protocol.from_dict({"rest_tilt_deg": 10, "close_slow_zone_mm": 2, "hold_settled_mm": 0.3, "early_exit": False})
    assert pr.rest_tilt == pytest.approx(np.radians(10))
    assert pr.close_slow_zone == pytest.approx(0.002)
    assert pr.hold_settled_m == pytest.approx(0.0003)
    assert Protocol.from_dict(pr.to_config()) == pr
    assert pr.lift_height_for(0.1) == 0.15 and pr.lift_height_for(0.3) == 0.25
    with pytest.raises(InputError, match="protocol.rest_tilt"):
        Protocol.from_dict({"rest_tilt": 10})
    with pytest.raises(InputError, match="protocol.hold_seconds"):
        Protocol.from_dict({"hold_seconds": -1})


# ------------------------------------------------------------------ the closing controller without physics


def test_breakaway_distal_touch_locks_both_and_proximal_touch_frees_the_distal():
    hand = load_hand(REPO / "config/hands/barrett/hand.yaml")
    ctl = make_controller(hand, np.asarray(hand.efforts))
    q = hand.q_from_a(hand.open_dofs())
    ctl.start(q)
    zero = np.zeros(hand.n_q)
    t1 = ctl.update(q, zero, {}, 0.1).copy()
    prox, dist = hand.joint_index("bh_j12"), hand.joint_index("bh_j13")
    speed = hand.velocities[prox]  # the URDF velocity limit: the real hand's closing speed
    assert t1[prox] - q[prox] == pytest.approx(0.1 * speed, rel=1e-5)
    assert t1[dist] - q[dist] == pytest.approx(0.333333 * (t1[prox] - q[prox]), rel=1e-4)  # coupled
    # f1's proximal link touches: its proximal stops where it is, its distal goes on alone
    q_now = t1.copy()
    t2 = ctl.update(q_now, zero, {"bh_f1_prox": 0.0}, 0.1).copy()
    assert t2[prox] == pytest.approx(q_now[prox])
    assert t2[dist] > q_now[dist]
    # f2's distal link touches first: the clutch breaks away and the distal is resisted: both stop
    p2, d2 = hand.joint_index("bh_j22"), hand.joint_index("bh_j23")
    t3 = ctl.update(t2, zero, {"bh_f2_dist": 0.0004}, 0.1).copy()
    assert (t3[p2], t3[d2]) == pytest.approx((t2[p2], t2[d2]))
    assert not ctl.done
    hold = ctl.hold_commands(t3)
    assert not hold.grip[prox] and hold.grip[dist]  # the TorqueSwitch keeps the proximal; the distal presses
    assert hold.speeds[dist] > 0 and hold.speeds[prox] == 0


def test_a_finger_slows_down_near_the_object_and_stops_within_the_touch_tolerance():
    hand = load_hand(REPO / "config/hands/barrett/hand.yaml")
    ctl = make_controller(hand, np.asarray(hand.efforts), slow_zone=0.01, creep=0.1)
    q = hand.q_from_a(hand.open_dofs())
    prox = hand.joint_index("bh_j12")
    ctl.start(q)
    far = ctl.update(q, np.zeros(hand.n_q), {}, 0.01)[prox] - q[prox]
    ctl.start(q)
    near = ctl.update(q, np.zeros(hand.n_q), {"bh_f1_dist": 0.003}, 0.01)[prox] - q[prox]
    assert near == pytest.approx(far * (0.003 - ctl.tol) / 0.01, rel=1e-6)
    ctl.start(q)
    at = ctl.update(q, np.zeros(hand.n_q), {"bh_f1_dist": 0.0006}, 0.01)[prox] - q[prox]
    assert at == pytest.approx(far * 0.1, rel=1e-6)  # the creep floor


def test_torque_alone_is_no_stall_but_torque_without_motion_is():
    hand = load_hand(REPO / "config/hands/sdh/hand.yaml")
    ctl = make_controller(hand, np.asarray(hand.efforts))
    q = hand.q_from_a(hand.open_dofs())
    ctl.start(q)
    prox, dist = hand.joint_index("sdh_f1_prox_j"), hand.joint_index("sdh_f1_dist_j")
    tau = np.zeros(hand.n_q)
    tau[prox] = 1.0  # far above the 0.2 N*m threshold
    t1 = ctl.update(q, tau, {}, 0.05).copy()
    t2 = ctl.update(t1, tau, {}, 0.05).copy()  # it moved as commanded: accelerating, not resisted
    assert t2[prox] > t1[prox]
    t3 = ctl.update(t1, tau, {}, 0.05).copy()  # it did not move since: resisted, so it stalls
    assert t3[prox] == pytest.approx(t1[prox])
    assert t3[dist] > t2[dist]  # a stall of the proximal is a touch of its link: the distal goes on


def test_tactile_stop_blocks_touching_link_and_continues_the_next():
    hand = load_hand(REPO / "config/hands/sdh/hand.yaml")
    ctl = make_controller(hand, np.asarray(hand.efforts))
    q = hand.q_from_a(hand.open_dofs())
    ctl.start(q)
    prox, dist = hand.joint_index("sdh_f1_prox_j"), hand.joint_index("sdh_f1_dist_j")
    t1 = ctl.update(q, np.zeros(hand.n_q), {}, 0.05).copy()
    t2 = ctl.update(t1, np.zeros(hand.n_q), {"sdh_f1_prox": 0.0}, 0.05).copy()
    assert t2[prox] == pytest.approx(t1[prox])
    assert t2[dist] > t1[dist]
    t3 = ctl.update(t2, np.zeros(hand.n_q), {"sdh_f1_dist": 0.0}, 0.05).copy()
    assert t3[dist] == pytest.approx(t2[dist])
    hold = ctl.hold_commands(t3)
    assert hold.grip[prox] and hold.grip[dist]  # both its links touched: both press
    other = hand.joint_index("sdh_f2_prox_j")
    assert not hold.grip[other]  # a finger that touched nothing holds where it stopped


def test_unknown_closing_strategy_is_named():
    hand = load_hand(REPO / "config/hands/parallel_jaw/hand.yaml")
    hand = copy.copy(hand)
    hand.closing = type(hand.closing)("magnetic", 0.01, 0.001)
    with pytest.raises(InputError, match="unknown closing strategy 'magnetic'"):
        make_controller(hand, np.ones(hand.n_q))


def test_tilted_pose_turns_gravity_in_the_palm_frame_by_the_angle():
    from graspqm.simulation.execute import tilted_pose

    orn = tuple(Rotation.from_euler("xyz", [0.3, -0.7, 1.1]).as_quat())
    pos, pivot = (0.1, 0.2, 0.3), (0.1, 0.25, 0.2)
    new_pos, new_orn = tilted_pose(pos, orn, pivot, np.radians(45))
    g = np.array([0.0, 0.0, -1.0])
    before = Rotation.from_quat(orn).inv().apply(g)
    after = Rotation.from_quat(new_orn).inv().apply(g)
    assert np.degrees(np.arccos(np.clip(before @ after, -1, 1))) == pytest.approx(45.0, abs=1e-4)  # pybullet computes in float32
    # the pivot keeps its place in the turned palm frame (the hand swings about the object's centre)
    rel = Rotation.from_quat(orn).inv().apply(np.subtract(pivot, pos))
    rel_new = Rotation.from_quat(new_orn).inv().apply(np.subtract(pivot, new_pos))
    np.testing.assert_allclose(rel, rel_new, atol=1e-6)


def test_a_gravity_tilt_turns_the_held_box_by_the_tilt_in_the_palm_frame(box, jaw):
    t = trial(box, **CENTRED)
    t.tilt = np.radians(45.0)
    with World(box, jaw, Protocol.from_dict(FAST), ["light"]) as w:
        rest = w.rest(0, "light")
        row = execute(w, t, 0.06)
        palm_end = w.palm_pose()[1]
        obj_end = w.object_state()[0]
    assert row["outcome"] == "stable" and row["last_phase"] == "hold"
    grasp_orn = Rotation.from_quat(rest.obj_orn) * Rotation.from_quat(t.palm_quat)
    g = np.array([0.0, 0.0, -1.0])
    before = grasp_orn.inv().apply(g)
    after = Rotation.from_quat(palm_end).inv().apply(g)
    # the arm's constraint follows the commanded turn to within a degree
    assert np.degrees(np.arccos(np.clip(before @ after, -1, 1))) == pytest.approx(45.0, abs=1.0)
    assert obj_end[2] - rest.com_pos[2] > 0.03  # still up in the hand


def test_redraw_rounds_reach_min_votes_and_do_not_depend_on_the_sharding(box, jaw):
    cands = candidates(box, n=3)
    # candidate 2 comes down on the box's top: every trial collides on the approach, it never gets a vote
    pos, quat = palm_pose(box, height=CENTRED["height"], x=0.035)
    cands.loc[2, ["px", "py", "pz", "qx", "qy", "qz", "qw"]] = [*pos, *quat]
    pert = {"pose_noise": {"samples": 1, "translation_m": 0.002}, "min_votes": 3, "max_draws": 4,
            "gravity_tilts_deg": [0, 30]}
    pr = {**FAST, "run_on_collisions": False}
    one = run_shard(cands, box, jaw, ["light"], 0, 1, pr, pert, 5)
    two = pd.concat([run_shard(cands, box, jaw, ["light"], k, 2, pr, pert, 5) for k in range(2)])
    two = two.sort_values(["candidate", "trial"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(one.drop(columns=list(TIMING_COLUMNS)), two.drop(columns=list(TIMING_COLUMNS)))
    ran = one[one["failure_mode"] != "infeasible_pose"]
    draws = ran.groupby("candidate")["noise_draw"].apply(list).to_dict()
    assert draws[0] == [0, 1, 2] and draws[1] == [0, 1, 2]  # three votes, then stop
    assert draws[2] == [0, 1, 2, 3]  # never a vote: up to max_draws
    assert set(ran.loc[ran["noise_draw"] % 2 == 1, "gravity_tilt_deg"]) == {30.0}
    assert (ran.loc[ran["noise_draw"] > 0, "noise_dx"] != 0).all()


def test_a_noisy_trial_runs_on_through_its_approach_collision(box, jaw):
    t = trial(box, height=CENTRED["height"], x=0.035)
    with World(box, jaw, Protocol.from_dict(FAST), ["light"]) as w:
        stop = execute(w, Trial(**{**t.__dict__, "nominal": True}), 0.06)
        run_on = execute(w, t, 0.06)
    assert (stop["outcome"], stop["failure_mode"], stop["final_outcome"]) == ("excluded", "approach_collision",
                                                                              "excluded")
    # the paper's exception is still recorded; the trial went on and was scored by its final state
    assert (run_on["outcome"], run_on["failure_mode"]) == ("excluded", "approach_collision")
    assert run_on["final_outcome"] in ("stable", "unstable") and run_on["steps"] > stop["steps"]


def test_noisy_trials_run_on_only_in_the_rounds_the_outcome_policy_counts(box, jaw):
    cands = candidates(box, n=3).iloc[[2]].copy()
    # every trial of this candidate collides on the approach: no paper vote, so it draws up to max_draws
    pos, quat = palm_pose(box, height=CENTRED["height"], x=0.035)
    cands[["px", "py", "pz", "qx", "qy", "qz", "qw"]] = [[*pos, *quat]]
    pert = {**ONE_DRAW, "pose_noise": {**ONE_DRAW["pose_noise"], "translation_m": 0.002}, "min_votes": 3,
            "max_draws": 6}
    ex = run_shard(cands, box, jaw, ["light"], 0, 1, FAST, pert, 5)
    ran = ex[ex["failure_mode"] != "infeasible_pose"].set_index("noise_draw")
    assert list(ran.index) == [0, 1, 2, 3, 4, 5] and set(ran["outcome"]) == {"excluded"}
    # draw 0 is nominal (never runs on); draws 1-3 run on and give the outcome policy its 3 votes;
    # from draw 4 on that policy counts nothing more, so a collision ends the trial
    assert set(ran.loc[[1, 2, 3], "final_outcome"]) <= {"stable", "unstable"}
    assert set(ran.loc[[0, 4, 5], "final_outcome"]) == {"excluded"}
    assert ran.loc[[4, 5], "steps"].max() < ran.loc[[1, 2, 3], "steps"].min()
    # the labels count the same rounds: the outcome policy's votes are draws 1-3
    from graspqm.labels import voting_outcome
    from graspqm.perturbations import Perturbations

    vote = voting_outcome(ran.reset_index(), "outcome", rule=Perturbations(samples=1, min_votes=3))
    assert list(vote != "excluded") == [False, True, True, True, False, False]


def test_protocol_reads_the_run_on_and_tilt_keys():
    pr = Protocol.from_dict({"run_on_collisions": False, "tilt_speed_deg": 45, "tilt_settle_seconds": 0.1})
    assert pr.run_on_collisions is False and pr.tilt_speed == pytest.approx(np.radians(45))
    assert pr.to_config()["tilt_speed_deg"] == pytest.approx(45)
    with pytest.raises(InputError, match="protocol.run_on_collisions"):
        Protocol.from_dict({"run_on_collisions": "yes"})
    with pytest.raises(InputError, match="protocol.tilt_speed"):
        Protocol.from_dict({"tilt_speed_deg": 0})


def _down(w, x, z):
    """The jaw's palm pointing straight down at world (x, 0, z), fingers open, at rest."""
    orn = tuple(Rotation.from_euler("x", np.pi).as_quat())
    w.set_hand_pose((x, 0.0, z), orn, reset=True)
    w.reset_joints(np.array([0.04, 0.04]))
    return orn


def test_clear_travel_stops_exactly_where_the_table_comes_within_the_clearance(box, jaw):
    # far from the box, straight down: the table limits the travel, and the hand's height
    # above the table falls by exactly the distance travelled
    with World(box, jaw, Protocol(), ["light"]) as w:
        w.start_trial(w.rest(0, "light"), "light", 0.5)
        orn = _down(w, 0.3, 0.2)
        gap0 = w.hand_clearance(1.0)[1]
        travel = clear_travel(w, (0.3, 0.0, 0.2), np.array([0.0, 0.0, -1.0]), orn, 0.15, 0.003)
        assert travel == pytest.approx(min(0.15, gap0 - 0.003), abs=1e-6)
        _down(w, 0.3, 0.2 - travel)
        if travel < 0.15:
            assert w.hand_clearance(1.0)[1] == pytest.approx(0.003, abs=1e-6)
        # sideways the table never comes nearer: the whole path is clear
        orn = _down(w, 0.3, 0.2)
        assert clear_travel(w, (0.3, 0.0, 0.2), np.array([1.0, 0.0, 0.0]), orn, 0.05, 0.003) == pytest.approx(0.05)


def test_clear_travel_keeps_the_clearance_to_the_object_and_leaves_the_hand_where_it_was(box, jaw):
    # coming down onto the box's top face (shifted 3.5 cm): the travel ends at least 3 mm short of it
    with World(box, jaw, Protocol(), ["light"]) as w:
        rest = w.rest(0, "light")
        w.start_trial(rest, "light", 0.5)
        x, z = rest.com_pos[0] + 0.035, rest.com_pos[2] + 0.15
        orn = _down(w, x, z)
        travel = clear_travel(w, (x, 0.0, z), np.array([0.0, 0.0, -1.0]), orn, 0.1, 0.003)
        assert np.allclose(w.palm_pose()[0], (x, 0.0, z), atol=1e-9)  # left at the start
        assert 0.0 < travel < 0.1
        _down(w, x, z - travel)
        gap = w.hand_clearance(1.0)[0]
        assert 0.003 - 1e-6 <= gap < 0.003 + 0.001  # advanced to within a step (1 mm) of the clearance


def test_skipping_the_clear_approach_keeps_the_outcome_and_saves_steps(box, jaw):
    rows = {}
    # the finger that lands on the box's top stops at its collision (no run-on): what the hand does
    # on the box after it is chaotic, and its length is not the approach's
    on_top = trial(box, height=CENTRED["height"], x=0.035)
    on_top.run_on = False
    for clearance in (0.0, 3.0):
        with World(box, jaw, Protocol.from_dict({**FAST, "approach_clearance_mm": clearance}), ["light"]) as w:
            rows[clearance] = (execute(w, trial(box, **CENTRED), 0.06), execute(w, on_top, 0.06))
    for full, skip in zip(rows[0.0], rows[3.0]):
        assert (skip["outcome"], skip["failure_mode"], skip["failure_phase"]) == \
            (full["outcome"], full["failure_mode"], full["failure_phase"])
        assert skip["steps"] < full["steps"]
    assert rows[3.0][0]["outcome"] == "stable" and rows[3.0][1]["failure_mode"] == "approach_collision"


def test_breakaway_distal_curls_on_past_a_touch_its_turn_moves_out_of():
    # The physics controller asks the touch's point and normal (pybullet's closest point): a
    # distal touch that the distal's own turn moves out of trips the clutch (the proximal
    # stops) but leaves the distal closing; one it presses stops both (the planner's rule).
    from graspqm.kinematics import fk, joint_jacobian

    hand = load_hand(REPO / "config/hands/barrett/hand.yaml")
    q = hand.q_from_a(hand.open_dofs())
    prox, dist = hand.joint_index("bh_j12"), hand.joint_index("bh_j13")
    F = fk(hand, q[None])["bh_f1_dist"][0]
    point = F[:3, 3] + F[:3, :3] @ np.array([0.03, 0.0, 0.0])
    v = joint_jacobian(hand, q[None], "bh_f1_dist", point[None])[0][:, dist]
    zero = np.zeros(hand.n_q)
    for normal, distal_goes_on in ((-v, True), (v, False)):
        ctl = make_controller(hand, np.asarray(hand.efforts))
        ctl.start(q)
        t1 = ctl.update(q, zero, {}, 0.1).copy()
        t2 = ctl.update(t1, zero, {"bh_f1_dist": 0.0004}, 0.1, lambda ln: (point, normal)).copy()
        assert t2[prox] == pytest.approx(t1[prox])
        assert bool(t2[dist] > t1[dist] + 1e-6) is distal_goes_on
    # the closest point comes from pybullet in the world frame; World.touch_point turns it into the palm frame


def test_touch_point_is_the_closest_point_in_the_palm_frame_with_the_normal_into_the_object(box, jaw):
    # The jaw pointing down over the box, tilted 30 deg about world y: each pad's closest point,
    # taken back to the world, is pybullet's, and the normal points from the pad into the box.
    with World(box, jaw, Protocol(), ["light"]) as w:
        rest = w.rest(0, "light")
        w.start_trial(rest, "light", 0.5)
        orn = tuple((Rotation.from_euler("y", 0.5) * Rotation.from_euler("x", np.pi)).as_quat())
        centre = np.asarray(rest.com_pos)
        w.set_hand_pose(tuple(centre + [0.0, 0.0, SIDE / 2 + 0.045]), orn, reset=True)
        w.reset_joints(np.array([0.04, 0.04]))
        near = w.link_distances(0.2)
        assert near
        pos, porn = w.palm_pose()
        R = Rotation.from_quat(porn).as_matrix()
        for ln in near:
            point, normal = w.touch_point(ln)
            pt = w._nearest[ln]
            np.testing.assert_allclose(R @ point + pos, pt[5], atol=1e-7)
            np.testing.assert_allclose(R @ normal, -np.asarray(pt[7]), atol=1e-7)
            # from the pad's point along the normal lies the object's point
            np.testing.assert_allclose(pt[5] + near[ln] * (R @ normal), pt[6], atol=1e-6)
        assert w.touch_point("no_such_link") is None
