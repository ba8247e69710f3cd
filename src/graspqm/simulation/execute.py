"""One execution of a candidate grasp, following the paper's protocol (docs/simulation.md).

Steps (``docs/simulation.md`` gives every threshold and why):

1. restore the object resting in the trial's stable pose, re-issue the dynamics;
   check it stays at rest (else ``object_moved_before_grasp``);
2. the hand at the pre-grasp pose (grasp pose moved back by the standoff), fingers
   at ``q_open``; approach along the approach axis (``approach_collision`` when the
   hand touches the object before the last few millimetres or moves it;
   ``table_collision`` when it touches the table);
3. close by the hand's closing rule (:mod:`graspqm.planning.closing_rule`, the planner's too)
   until every finger has stopped (touch, stall, limit, or the timeout);
   ``dropped_while_closing`` when the object topples meanwhile;
4. hold as the hand holds (locked joints keep their angle, gripping joints press with
   their force cap), let the force build (squeeze); the realised grasp (links, points
   and normals touching the object, how far it moved while closing) is recorded;
5. lift 15 cm (25 cm for large objects) on a minimum-jerk path; for a gravity-tilt trial
   the palm then turns by ``tilt`` about a horizontal axis through the object's centre of
   mass (gravity pulls along another direction of the grasp); hold 3 s;
6. stable = the object still touches the hand, is clear of the table and has risen.

Broken physics (NaN, runaway speed, deep penetration, object leaving the
workspace) at any point is ``unstable_simulation``. With ``early_exit`` a trial stops
as soon as its outcome is settled; without it every phase runs to the end and the
first recorded failure decides. A noisy trial that collides on the approach (the
paper's exception, ``outcome`` excluded) runs on when ``run_on_collisions``, and its
final state is recorded as ``final_outcome`` / ``final_failure_mode`` for the
``outcome`` exclusion policy (docs/simulation.md, "Exclusion policies").
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from .controller import make_controller
from .protocol import EXCLUDED_MODES, RUN_ON_MODES, Protocol
from .world import World, tilt


@dataclass
class Trial:
    """One trial's inputs: the candidate's pose and joints and the perturbation.

    Attributes
    ----------
    palm_pos : (3,) float
        Palm position at the grasp pose, object frame (m).
    palm_quat : (4,) float
        Palm orientation, object frame (x, y, z, w).
    standoff : float
        m, pre-grasp distance back along the approach axis.
    q_open : (n_q,) float
    stable_pose : int
    weight_variant : str
    noise : (6,) float
        dx, dy, dz (m), rx, ry, rz (rotation vector, rad), in the palm frame.
    friction : float
        Object-finger friction coefficient of this trial.
    tilt : float
        rad, the hold-phase gravity tilt: after the lift the palm turns by this about
        :data:`TILT_AXIS` through the object's centre of mass (0: no turn).
    nominal : bool
        The nominal draw (no pose noise): it never runs on through a collision.
    run_on : bool
        A noisy trial may run on through a collision (when the protocol's
        ``run_on_collisions`` allows): off where no policy would score its final state.
    """

    palm_pos: np.ndarray
    palm_quat: np.ndarray
    standoff: float
    q_open: np.ndarray
    stable_pose: int
    weight_variant: str
    noise: np.ndarray = field(default_factory=lambda: np.zeros(6))
    friction: float = 0.5
    tilt: float = 0.0
    nominal: bool = False
    run_on: bool = True


#: World axis the palm turns about for a gravity tilt (horizontal: gravity, perpendicular to it,
#: then turns by exactly the tilt angle in the palm frame).
TILT_AXIS = (1.0, 0.0, 0.0)


def tilted_pose(pos, orn, pivot, angle: float, axis=TILT_AXIS) -> tuple:
    """The pose (pos, orn) turned by ``angle`` (rad) about ``axis`` (world, unit) through ``pivot``."""
    q = p.getQuaternionFromAxisAngle(axis, float(angle))
    rel = (pos[0] - pivot[0], pos[1] - pivot[1], pos[2] - pivot[2])
    new_pos, new_orn = p.multiplyTransforms((0, 0, 0), q, rel, orn)
    return (new_pos[0] + pivot[0], new_pos[1] + pivot[1], new_pos[2] + pivot[2]), new_orn


class _Failed(Exception):
    """A settled failure, raised to leave the trial early."""

    def __init__(self, mode: str, phase: str):
        self.mode, self.phase = mode, phase


class _Run:
    """State of one execution while it runs."""

    def __init__(self, world: World, trial: Trial, lift_height: float):
        self.w, self.t, self.pr = world, trial, world.protocol
        self.lift_height = lift_height
        self.failure: tuple[str, str] | None = None  # (mode, phase) of the first failure
        self.phase = "settle"
        self.tick_dt = self.pr.control_every * self.pr.dt
        self.no_contact_time = 0.0  # s without hand-object contact (lift and hold)
        self.completed = False  # the hold ran to its end
        self.links_at_lift = 0  # hand links touching the object when the lift starts
        self.realised = ([], np.zeros((0, 3)), np.zeros((0, 3)))  # links, points, normals at the lift's start
        self.closing_shift = math.nan  # m the object moved from the start of closing to the lift
        self.realised_q = np.asarray(trial.q_open, dtype=float)  # joint values at the lift's start
        # a noisy trial runs on through an approach/table collision: its final state is scored by the
        # outcome policy; run_failure is the first failure after that collision
        self.run_on = bool(self.pr.run_on_collisions) and trial.run_on and not trial.nominal
        self.run_failure: tuple[str, str] | None = None

    def running_on(self) -> bool:
        """The paper's exception happened (a collision on the way) and the trial runs on."""
        return self.run_on and self.failure is not None and self.failure[0] in RUN_ON_MODES

    def deciding(self) -> tuple[str, str] | None:
        """The failure that decides what is still being simulated (the run-on one while running on)."""
        return self.run_failure if self.running_on() else self.failure

    def fail(self, mode: str) -> None:
        if self.failure is None:
            self.failure = (mode, self.phase)
        elif self.running_on() and mode not in RUN_ON_MODES and self.run_failure is None:
            self.run_failure = (mode, self.phase)
        if mode == "unstable_simulation":
            raise _Failed(mode, self.phase)
        if not self.pr.early_exit:
            return
        if self.running_on() and mode in RUN_ON_MODES:
            return  # the paper's exception is recorded; the final state is still to come
        raise _Failed(mode, self.phase)

    def ticks(self, seconds: float) -> int:
        return max(0, math.ceil(seconds / self.tick_dt - 1e-9))

    def check_physics(self) -> tuple:
        """Object state; ``unstable_simulation`` on NaN, runaway, leaving the workspace, deep penetration."""
        pos, orn, lin, ang = state = self.w.object_state()
        pr = self.pr
        # plain math on the 9 numbers: this runs every tick, numpy's overhead would show in the benchmark
        if not all(map(math.isfinite, (*pos, *lin, *ang))):
            self.fail("unstable_simulation")
        if math.hypot(*lin) > pr.max_speed or math.hypot(*ang) > pr.max_spin:
            self.fail("unstable_simulation")
        if math.dist(pos, self.rest.com_pos) > pr.workspace_radius or pos[2] < -pr.max_penetration:
            self.fail("unstable_simulation")
        return state

    def object_contacts(self):
        n_hand, table, dmin, links = self.w.object_contacts()
        if dmin < -self.pr.max_penetration:
            self.fail("unstable_simulation")
        return n_hand, table, links

    # ------------------------------------------------------------------ phases
    def run(self) -> dict:
        w, t, pr = self.w, self.t, self.pr
        self.rest = w.rest(t.stable_pose, t.weight_variant)
        if not self.rest.ok:
            self.failure = ("object_moved_before_grasp", "settle")
            return self.result(contacts=(0, True, set()))
        w.start_trial(self.rest, t.weight_variant, t.friction)
        try:
            self.settle()
            self.approach()
            self.close()
            self.lift()
            self.tilt()
            self.hold()
        except _Failed:
            pass
        return self.result()

    def settle(self) -> None:
        """The object, just restored with this trial's friction, must stay at rest."""
        w, pr = self.w, self.pr
        w.step(pr.steps(pr.rest_check_seconds))
        pos, orn, lin, ang = self.check_physics()
        moved = math.dist(pos, self.rest.com_pos)
        if math.hypot(*lin) > pr.rest_speed or moved > pr.approach_move_tol or tilt(self.rest.up, orn) > pr.rest_tilt:
            self.fail("object_moved_before_grasp")

    def grasp_pose(self) -> tuple:
        """Palm pose at the grasp, world frame, noise applied in the palm frame."""
        t = self.t
        pos, orn = p.multiplyTransforms(self.rest.obj_pos, self.rest.obj_orn, tuple(t.palm_pos), tuple(t.palm_quat))
        noise = np.asarray(t.noise, dtype=float)
        angle = float(np.linalg.norm(noise[3:]))
        if angle > 0:
            axis = noise[3:] / angle
            dq = (*(axis * math.sin(angle / 2)), math.cos(angle / 2))  # rotation-vector -> quaternion
        else:
            dq = (0.0, 0.0, 0.0, 1.0)
        return p.multiplyTransforms(pos, orn, tuple(noise[:3]), dq)

    @property
    def phase(self) -> str:
        """The protocol step under way, kept on the world (an observer of it reads it there)."""
        return self.w.phase

    @phase.setter
    def phase(self, name: str) -> None:
        self.w.phase = name

    def approach(self) -> None:
        w, t, pr = self.w, self.t, self.pr
        self.phase = "approach"
        pos, orn = self.grasp_pose()
        axis = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3) @ np.asarray(w.hand_model.approach_axis)
        pos = np.asarray(pos)
        pre = pos - t.standoff * axis
        self.grasp_pos, self.grasp_orn = pos, orn
        w.set_hand_pose(tuple(pre), orn, reset=True)
        w.reset_joints(np.asarray(t.q_open, dtype=float))
        n_path = self.ticks(t.standoff / pr.approach_speed)
        n_total = n_path + self.ticks(pr.approach_settle_seconds)
        rest_pos = self.rest.com_pos
        k0 = self._clear_ticks(pre, axis, orn, n_path)
        if k0:
            # the path up to tick k0 is clear by approach_clearance: no contact could arise there, so
            # the hand starts at tick k0, moving at the approach speed (docs/simulation.md, "The clear part of the approach")
            w.set_hand_pose(tuple(pre + (k0 / n_path) * t.standoff * axis), orn, reset=True,
                            velocity=tuple(pr.approach_speed * axis))
        for k in range(k0 + 1, n_total + 1):
            s = min(1.0, k / n_path) if n_path else 1.0
            if k <= n_path:
                w.set_hand_pose(tuple(pre + s * t.standoff * axis), orn)
            w.step(pr.control_every)
            state = self.check_physics()
            n_obj, table, _ = w.hand_contacts()
            remaining = (1.0 - s) * t.standoff
            if n_obj and remaining > pr.approach_contact_margin:
                self.fail("approach_collision")
            if math.dist(state[0], rest_pos) > pr.approach_move_tol or \
                    tilt(self.rest.up, state[1]) > pr.approach_rot_tol:
                self.fail("approach_collision")
            if table:
                self.fail("table_collision")

    def _clear_ticks(self, pre: np.ndarray, axis: np.ndarray, orn, n_path: int) -> int:
        """Approach ticks the hand can skip (:func:`clear_travel`, in whole ticks of the path)."""
        t = self.t
        if self.pr.approach_clearance <= 0.0 or n_path == 0:
            return 0
        tick_len = t.standoff / n_path
        travel = clear_travel(self.w, pre, axis, orn, t.standoff, self.pr.approach_clearance, min_step=tick_len)
        return min(n_path, int(math.floor(travel / tick_len + 1e-9)))

    def close(self) -> None:
        """Close by the hand's rule (touches seen every ``close_control_every`` steps), then hold
        as the hand holds and let the grip build (squeeze); record the realised grasp."""
        w, pr = self.w, self.pr
        self.phase = "close"
        ctl = make_controller(w.hand_model, w.caps, pr.close_speed_scale, slow_zone=pr.close_slow_zone,
                              creep=pr.close_creep, grip_travel=pr.grip_travel, grip_travel_m=pr.grip_travel_m)
        self.shift_from = w.object_state()[0]
        targets = ctl.start(np.asarray(self.t.q_open, dtype=float))
        every = pr.close_control_every
        dt = every * pr.dt
        zone = pr.close_slow_zone + ctl.tol
        n = max(0, math.ceil(pr.close_timeout / dt - 1e-9))
        for _ in range(n):
            if ctl.done:
                break
            q, tau = w.joint_states()
            targets = ctl.update(q, tau, w.link_distances(zone), dt, w.touch_point)
            w.set_motors(targets)
            w.step(every)
            self._check_topple()
        self.closed = ctl.done
        q, _ = w.joint_states()
        hold = ctl.hold_commands(q)
        self.phase = "squeeze"
        # the grip force ramps up over the squeeze: a quasi-static squeeze, not a blow
        n_squeeze = self.ticks(pr.squeeze_seconds)
        for k in range(n_squeeze):
            w.set_hold(hold, force_scale=(k + 1) / n_squeeze)
            w.step(pr.control_every)
            self._check_topple()
        if n_squeeze == 0:
            w.set_hold(hold)
        self.realised = w.realised_contacts()
        self.realised_q = w.joint_states()[0]
        self.closing_shift = math.dist(w.object_state()[0], self.shift_from)
        self.links_at_lift = len(self.realised[0])

    def _check_topple(self) -> None:
        state = self.check_physics()
        z0 = self.rest.com_pos[2]
        if state[0][2] < z0 - self.pr.topple_drop * z0:
            self.fail("dropped_while_closing")

    def _watch_grip(self, mode: str, dt: float) -> tuple:
        """Record ``mode`` once the object has been out of the hand for ``lost_seconds``."""
        self.check_physics()
        contacts = self.object_contacts()
        if contacts[0] == 0:
            self.no_contact_time += dt
            if self.no_contact_time >= self.pr.lost_seconds - 1e-9:
                self.fail(mode)
        else:
            self.no_contact_time = 0.0
        return contacts

    def lift(self) -> None:
        w, pr = self.w, self.pr
        self.phase = "lift"
        start = np.asarray(w.palm_pose()[0])
        orn = self.grasp_orn
        h = self.lift_height
        self.lifted_pos = (float(start[0]), float(start[1]), float(start[2] + h))
        n = max(1, self.ticks(h / pr.lift_speed))
        for k in range(1, n + 1):
            s = k / n
            z = h * (10 * s**3 - 15 * s**4 + 6 * s**5)  # minimum jerk: smooth start and stop
            w.set_hand_pose((start[0], start[1], start[2] + z), orn)
            w.step(pr.control_every)
            self._watch_grip("slipped_during_lift", self.tick_dt)
        # the lift failed: after it the hand only holds (a tilt turns about the object's centre of mass),
        # so an object that did not rise cannot rise later. Recorded as this trial's failure with or
        # without early exit: the object may still drop out of the hand in the hold, which is not a
        # failure of its own (without early exit it once became dropped_during_hold instead)
        if self.deciding() is None and not self._lifted(self.object_contacts()):
            self.fail("not_lifted")

    def tilt(self) -> None:
        """The gravity tilt: the palm turns by ``trial.tilt`` about :data:`TILT_AXIS` through the
        object's centre of mass, on a minimum-jerk path at mean ``tilt_speed``, then settles."""
        angle = float(self.t.tilt)
        if angle <= 0.0:
            return
        w, pr = self.w, self.pr
        self.phase = "tilt"
        pivot = w.object_state()[0]
        pos, orn = self.lifted_pos, self.grasp_orn
        n = max(1, self.ticks(angle / pr.tilt_speed))
        for k in range(1, n + 1):
            s = k / n
            w.set_hand_pose(*tilted_pose(pos, orn, pivot, angle * (10 * s**3 - 15 * s**4 + 6 * s**5)))
            w.step(pr.control_every)
            self._watch_grip("dropped_during_tilt", self.tick_dt)
        for _ in range(self.ticks(pr.tilt_settle_seconds)):
            w.step(pr.control_every)
            self._watch_grip("dropped_during_tilt", self.tick_dt)

    def hold(self) -> None:
        self.phase = "hold"
        pr = self.pr
        # the hand is still: nothing to command, so the object is checked every other tick
        every = 2 * pr.control_every
        n = pr.steps(pr.hold_seconds)
        window = max(1, math.ceil(pr.steps(pr.hold_settled_seconds) / every))
        recent: list = []  # (object pose in the palm frame, joint values) of the last checks
        joint_tol = np.where(self.w.prismatic, pr.hold_settled_m, pr.hold_settled)
        done = 0
        while done < n:
            k = min(every, n - done)
            self.w.step(k)
            done += k
            contacts = self._watch_grip("dropped_during_hold", k * pr.dt)
            if pr.early_exit and contacts[0] > 0:
                recent.append(self._in_palm())
                if len(recent) > window:
                    del recent[0]
                    if self._still(recent, joint_tol) and self._lifted(contacts):
                        break  # settled: held still for hold_settled_seconds, nothing left to change it
            else:
                recent.clear()
        self.completed = True

    def _in_palm(self) -> tuple:
        """The object's pose in the palm frame and the joint values, for the settled-hold test."""
        w = self.w
        pos, orn = w.object_state()[:2]
        inv = p.invertTransform(*w.palm_pose())
        rel_pos, rel_orn = p.multiplyTransforms(*inv, pos, orn)
        return np.array(rel_pos), np.array(rel_orn), w.joint_states()[0]

    def _still(self, recent: list, joint_tol: np.ndarray) -> bool:
        """Every sample in the window within the settle tolerances of the newest one.

        The whole window is compared, not only its ends, so an oscillation that happens
        to come back is not taken for rest. With the palm still, gravity fixed and the
        grip at its caps, a grasp at rest in the hand stays at rest: the rest of the hold
        cannot change the outcome (the benchmark checks this against the full hold).
        """
        pos, orn, q = recent[-1]
        pr = self.pr
        for pos_i, orn_i, q_i in recent[:-1]:
            if np.linalg.norm(pos_i - pos) > pr.hold_settled_m:
                return False
            if 2.0 * math.acos(min(1.0, abs(float(orn_i @ orn)))) > pr.hold_settled:
                return False
            if np.any(np.abs(q_i - q) > joint_tol):
                return False
        return True

    def _lifted(self, contacts) -> bool:
        n_hand, table, _ = contacts
        rise = self.w.object_state()[0][2] - self.rest.com_pos[2]
        return n_hand > 0 and not table and rise >= self.pr.lifted_fraction * self.lift_height

    # ------------------------------------------------------------------ result
    def result(self, contacts=None) -> dict:
        w = self.w
        if contacts is None:
            n_hand, table, dmin, _ = w.object_contacts()
            contacts = (n_hand, table, set())
        pos = w.object_state()[0] if self.rest.ok else self.rest.com_pos
        rise = float(pos[2] - self.rest.com_pos[2])
        excluded = self.failure is not None and self.failure[0] in EXCLUDED_MODES
        lifted = self.completed and self._lifted(contacts)
        if excluded:
            outcome, mode = "excluded", self.failure[0]
        elif lifted:
            # the paper's criterion, on the final state only: without early exit a recorded loss of
            # contact does not decide, so the benchmark can compare the two
            outcome, mode = "stable", ""
        elif self.failure is not None:
            outcome, mode = "unstable", self.failure[0]
        else:
            outcome, mode = "unstable", "not_lifted" if contacts[0] > 0 else "dropped_during_hold"
        final, final_mode = outcome, mode
        if self.running_on():
            # the same criterion on the trial that ran on through its collision
            rf = self.run_failure
            if rf is not None and rf[0] == "unstable_simulation":
                final, final_mode = "excluded", rf[0]
            elif lifted:
                final, final_mode = "stable", ""
            elif rf is not None:
                final, final_mode = "unstable", rf[0]
            else:
                final, final_mode = "unstable", "not_lifted" if contacts[0] > 0 else "dropped_during_hold"
        return {
            "final_outcome": final,
            "final_failure_mode": final_mode,
            "outcome": outcome,
            "failure_mode": mode,
            "failure_phase": "" if outcome == "stable" else (self.failure[1] if self.failure else "end"),
            "last_phase": self.phase,
            "closed": bool(getattr(self, "closed", False)),
            "contacts_at_lift": int(self.links_at_lift),
            "closing_shift_mm": 1000.0 * float(self.closing_shift),
            "realised_links": list(self.realised[0]),
            "realised_points": np.asarray(self.realised[1], dtype=float).ravel().tolist(),
            "realised_normals": np.asarray(self.realised[2], dtype=float).ravel().tolist(),
            "realised_q": np.asarray(self.realised_q, dtype=float).tolist(),
            "object_rise": rise,
            "n_hand_contacts": int(contacts[0]),
            "touches_table": bool(contacts[1]),
        }


def clear_travel(world: World, pre, axis, orn, distance: float, clearance: float, min_step: float = 1e-3,
                 max_queries: int = 16) -> float:
    """How far (m, at most ``distance``) the hand, translating from the palm position ``pre``
    along the unit vector ``axis`` with its joints as they are, stays ``clearance`` m or more
    from the object and from the table.

    On pybullet's own collision shapes (:meth:`World.hand_clearance`), so it agrees with
    what the physics would touch. The object: conservative advancement (a hand ``d`` from
    it can translate by ``d - clearance`` in any direction and still be ``clearance``
    away), stopping once a step would be shorter than ``min_step`` or after
    ``max_queries``. The table: exact, since the hand's height above it changes by
    ``axis_z`` per metre of travel. The hand is left at ``pre``, at rest.
    """
    horizon = distance + clearance
    gap_obj, gap_table = world.hand_clearance(horizon)
    down = -float(axis[2])
    limit = distance if down <= 1e-9 else min(distance, (gap_table - clearance) / down)
    if gap_table < clearance or limit <= 0.0:
        return 0.0
    pre, axis = np.asarray(pre, dtype=float), np.asarray(axis, dtype=float)
    travel = 0.0
    for _ in range(max_queries):
        step = gap_obj - clearance
        if step < min_step or travel >= limit:
            break
        travel = min(limit, travel + step)
        world.set_hand_pose(tuple(pre + travel * axis), orn, reset=True)
        gap_obj = world.hand_clearance(horizon)[0]
    if travel > 0.0:
        world.set_hand_pose(tuple(pre), orn, reset=True)
    # conservative advancement keeps the object at least `clearance` away in exact arithmetic;
    # pybullet's distances are GJK estimates (a few nm of noise: 2.999997 mm for 3 on a box),
    # so a last gap more than 1 um short of it skips nothing
    return travel if gap_obj >= clearance - 1e-6 else 0.0


def execute(world: World, trial: Trial, lift_height: float) -> dict:
    """Run one execution in ``world``; returns the row's outcome fields.

    Returns
    -------
    dict
        ``outcome``, ``failure_mode``, ``failure_phase``, ``last_phase``, ``closed``
        (every finger stopped before the timeout), ``contacts_at_lift`` (hand links
        touching the object when the lift starts), ``closing_shift_mm``, ``realised_links``,
        ``realised_points`` and ``realised_normals`` (flat lists, object frame), ``realised_q``
        (joint values at the lift's start), ``object_rise`` (m, final centre-of-mass height over rest), ``n_hand_contacts``
        and ``touches_table`` (at the end), ``steps``, ``sim_seconds``,
        ``step_seconds`` (wall time in stepSimulation) and ``wall_seconds``.
    """
    world.rest(trial.stable_pose, trial.weight_variant)  # settling once per shard is not this trial's cost
    t0 = time.perf_counter()
    steps0, step_s0 = world.n_steps, world.step_seconds
    row = _Run(world, trial, lift_height).run()
    row["steps"] = world.n_steps - steps0
    row["sim_seconds"] = row["steps"] * world.protocol.dt
    row["step_seconds"] = world.step_seconds - step_s0
    row["wall_seconds"] = time.perf_counter() - t0
    return row


__all__ = ["Trial", "execute", "Protocol"]
