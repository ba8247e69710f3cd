"""The physics controller: closes the hand in pybullet by the hand's closing rule.

The rule (which joints move, which stop when a link touches, how each joint holds
once the hand has closed) is :mod:`graspqm.planning.closing_rule`, the one the kinematic
planner follows too. This controller feeds it what the physics sees:

- a link *touches* when pybullet's closest distance between it and the object is at
  most ``tol`` (the planner's touch tolerance, 0.5 mm), and the touch stops the joints
  that press its nearest point into the object (pybullet's closest point and normal,
  the planner's test), and a joint *stalls* when its
  motor torque has reached the DOF's strain threshold while it moved less than a
  quarter of what it was commanded (a resisted link the distance test missed, e.g.
  another finger or the table). Torque alone is no test: a finger accelerating in free
  air passes the SDH's 0.2 N*m threshold;
- a finger slows down near the object: its closing speed is scaled by
  ``(d - tol) / slow_zone`` (at least ``creep``), with ``d`` the closest distance of
  the links it still moves. At full speed a Barrett fingertip moves about 1.3 mm per
  physics step; without the slow-down it reaches the object between two tests and
  pushes it before it is seen to touch;
- a stopped joint holds where it stopped (a position target) until every finger has
  stopped: a finger that touched first does not push the object while the others
  are still on their way. Then :meth:`ClosingController.hold_commands` gives each
  closing joint the hand's own hold: ``lock`` = position hold where it stopped,
  ``grip`` = velocity control toward closing with the joint's force cap, so a blocked
  joint presses with exactly its cap.

The controller works on joint-space arrays in the hand's joint order
(``HandModel.joint_names``) and knows nothing of pybullet.
"""

from __future__ import annotations

import math

import numpy as np

from dataclasses import dataclass

from ..planning.closing import TOUCH_TOL
from ..kinematics import joint_jacobian
from ..planning.closing_rule import ClosingRule, make_rule, pressing_joints


@dataclass
class Hold:
    """Motor commands of the hold, (n_q,) each: position ``targets``; ``grip`` joints press
    with their cap (ramped in the squeeze), ``by_velocity`` ones toward ``speeds``."""

    targets: np.ndarray
    grip: np.ndarray
    by_velocity: np.ndarray
    speeds: np.ndarray


class ClosingController:
    """Close a hand in physics by its closing rule.

    Parameters
    ----------
    hand : graspqm.hands.HandModel
    caps : (n_q,) float
        Each joint's force/torque cap (N*m or N), the grip already scaled.
    speed_scale : float
        Fraction of the URDF velocity limits used to close.
    tol : float
        m: a link this close to the object touches (the planner's tolerance).
    slow_zone : float
        m: a finger whose moving links are closer than this to the object slows down.
    creep : float
        Smallest speed fraction in the slow zone.
    rule : ClosingRule, optional
        Default: the rule the hand's sidecar names.
    """

    def __init__(self, hand, caps: np.ndarray, speed_scale: float = 1.0, tol: float = TOUCH_TOL,
                 slow_zone: float = 0.01, creep: float = 0.1, grip_travel: float = math.inf,
                 grip_travel_m: float = math.inf, rule: ClosingRule | None = None):
        self.hand = hand
        self.rule = rule if rule is not None else make_rule(hand)
        self.caps = np.asarray(caps, dtype=float)
        self.tol, self.slow_zone, self.creep = float(tol), float(slow_zone), float(creep)
        prismatic = np.array([t == "prismatic" for t in hand.joint_types])
        self.grip_travel = np.where(prismatic, float(grip_travel_m), float(grip_travel))
        self.limits = np.asarray(hand.limits, dtype=float)
        velocities = np.asarray(hand.velocities, dtype=float) * float(speed_scale)
        n_q = len(hand.joint_names)
        self.threshold = np.full(n_q, np.inf)
        self.direction = np.zeros(n_q)      # closing direction of each finger joint (0: not closed by a finger)
        self.grip = np.zeros(n_q, dtype=bool)
        for d in hand.dofs:
            if d.role != "close":
                continue
            idx = [hand.joint_names.index(j) for j in d.joints]
            cap = float(np.min(self.caps[idx]))
            thr = d.strain_threshold if d.strain_threshold is not None else 0.1 * cap
            # a threshold the scaled motor cannot reach would never trigger: at most half the motor's force
            self.threshold[idx] = min(float(thr), 0.5 * cap)
        self.speed = []  # per finger: closing-parameter speed keeping every joint within its velocity limit
        for f in self.rule.fingers:
            moving = f.rates != 0
            self.direction[f.q_index] = np.sign(f.rates)
            self.grip[f.q_index] = [h == "grip" for h in f.hold]
            self.speed.append(float(np.min(velocities[f.q_index][moving] / np.abs(f.rates[moving])))
                              if moving.any() else 0.0)
        self.closed_limit = np.where(self.direction > 0, self.limits[:, 1], self.limits[:, 0])
        self.finger_joints = np.zeros(n_q, dtype=bool)
        for f in self.rule.fingers:
            self.finger_joints[f.q_index] = True
        self._thresholds = self.threshold.tolist()
        self._q_index = [f.q_index.tolist() for f in self.rule.fingers]
        self._moving_cache: dict = {}
        self.targets = np.zeros(n_q)
        self.active: list[np.ndarray] = []
        self.touched: set[str] = set()
        self.done = False

    @property
    def links(self) -> list[str]:
        """Every finger link, the ones whose distances :meth:`update` reads."""
        return self.rule.link_order

    def start(self, q_open: np.ndarray) -> np.ndarray:
        """Begin closing from ``q_open`` (n_q,); returns the first targets (n_q,)."""
        self.targets = np.asarray(q_open, dtype=float).copy()
        self._q_prev = None
        self._step = [0.0] * len(self.targets)  # target motion commanded at the last tick
        room = [np.abs(self.closed_limit[f.q_index] - self.targets[f.q_index]) for f in self.rule.fingers]
        self.active = self.rule.start(room)
        self.touched = set()
        self.done = not any(a.any() for a in self.active)
        return self.targets

    def update(self, q: np.ndarray, tau: np.ndarray, distance: dict, dt: float, contact=None) -> np.ndarray:
        """One controller tick of ``dt`` seconds.

        Parameters
        ----------
        q, tau : (n_q,) float
            Measured joint values and applied motor torques/forces.
        distance : dict of str to float
            Closest distance (m) of each finger link to the object; a link left out is
            farther than ``slow_zone``.
        dt : float
        contact : callable, optional
            ``contact(link) -> (point, normal)``: the touching link's nearest point and the
            normal into the object, palm frame (or None). With it a touch stops only the
            joints that press that point into the object (:func:`graspqm.planning.closing_rule.pressing_joints`),
            as the planner's touch does; without it every joint moving the link stops.

        Returns
        -------
        targets : (n_q,) float
            Position targets; :attr:`done` is True once every finger has stopped.
        """
        # This runs every physics step of the closing, so it works on Python floats and
        # on each finger's precomputed active set (:meth:`_moving`), not on small numpy
        # arrays: the same arithmetic in the same order, a third of the cost per tick.
        rule, all_done, inf = self.rule, True, math.inf
        ql = np.asarray(q, dtype=float).tolist()
        taul = np.asarray(tau, dtype=float).tolist()
        q_prev, self._q_prev = self._q_prev, ql
        commanded, self._step = self._step, [0.0] * len(ql)
        targets = self.targets.tolist()
        tol, slow_zone, creep, thresholds = self.tol, self.slow_zone, self.creep, self._thresholds
        for fi, f in enumerate(rule.fingers):
            act = self.active[fi]
            mv = self._moving(fi, act)
            if mv is None:
                continue
            before = act
            for k, ln in enumerate(f.links):
                if distance.get(ln, inf) <= tol:
                    self.touched.add(ln)
                    pressing = None
                    if contact is not None and (act & f.moves[k]).any():
                        pressing = self.pressing(fi, k, q, contact(ln))
                    act = rule.touch(fi, k, act, pressing)
            if q_prev is not None:
                for i, j in enumerate(self._q_index[fi]):
                    if abs(taul[j]) >= thresholds[j] and act[i] and abs(ql[j] - q_prev[j]) < 0.25 * commanded[j]:
                        act = rule.stall(fi, i, act)
            if act is not before:
                for j in f.q_index[before & ~act].tolist():
                    targets[j] = ql[j]  # hold where it stopped, no further travel
                mv = self._moving(fi, act)
            if mv is not None:
                links, joints = mv
                near = min((distance.get(ln, inf) for ln in links), default=inf)
                scale = 1.0 if near >= slow_zone + tol else max(creep, (near - tol) / slow_zone)
                speed, reached = self.speed[fi], []
                for i, j, rate, end, closing in joints:
                    t = targets[j] + rate * speed * scale * dt
                    self._step[j] = abs(rate) * speed * scale * dt
                    if (t >= end) if closing else (t <= end):
                        targets[j] = end
                        reached.append(i)
                    else:
                        targets[j] = t
                if reached:
                    act = act.copy()
                    act[reached] = False
                    mv = self._moving(fi, act)
            self.active[fi] = act
            all_done &= mv is None
        self.done = all_done
        self.targets = np.array(targets)
        return self.targets

    def pressing(self, fi: int, k: int, q: np.ndarray, near) -> np.ndarray | None:
        """(m,) bool: the joints of finger ``fi`` whose motion pushes link ``k``'s touching point
        into the object; ``near`` = (point, inward normal), palm frame (None: not known)."""
        if near is None:
            return None
        f = self.rule.fingers[fi]
        point, normal = near
        J = joint_jacobian(self.hand, np.asarray(q, dtype=float)[None], f.links[k], np.asarray(point)[None])[0]
        return pressing_joints((J[:, f.q_index] * f.rates).T, normal)

    def _moving(self, fi: int, act: np.ndarray):
        """Finger ``fi`` with active joints ``act``: None when none is active, else (the links
        the active joints move, [(i, q index, rate, closed limit, closes upward)] per active joint)."""
        key = (fi, act.tobytes())
        hit = self._moving_cache.get(key, False)
        if hit is not False:
            return hit
        f = self.rule.fingers[fi]
        if not act.any():
            out = None
        else:
            links = [ln for ln, m in zip(f.links, f.moves[:, act].any(axis=1).tolist()) if m]
            joints = [(i, int(f.q_index[i]), float(f.rates[i]), float(self.closed_limit[f.q_index[i]]),
                       bool(self.direction[f.q_index[i]] > 0)) for i in np.flatnonzero(act).tolist()]
            out = (links, joints)
        self._moving_cache[key] = out
        return out

    def hold_commands(self, q: np.ndarray) -> Hold:
        """The hand's own hold once closed.

        A ``lock`` joint holds where it is now. A ``grip`` joint presses toward closing
        with its force cap: with a finite ``grip_travel`` through a position target that
        far past where it stopped (the error saturates the motor, so a blocked joint
        presses with its cap, and it can follow a yielding object by that much only);
        with an infinite one under velocity control at its closing speed (it follows the
        object to its limit).

        Returns
        -------
        Hold
        """
        q = np.asarray(q, dtype=float)
        targets = np.where(self.finger_joints, q, self.targets)
        speeds = np.zeros(len(q))
        grip = np.zeros(len(q), dtype=bool)
        for fi, f in enumerate(self.rule.fingers):
            speeds[f.q_index] = f.rates * self.speed[fi]
            touched = np.array([ln in self.touched for ln in f.links])
            grip[f.q_index] = [h == "grip" for h in self.rule.holds(fi, touched)]
        by_velocity = grip & ~np.isfinite(self.grip_travel)
        by_target = grip & np.isfinite(self.grip_travel)
        pushed = q + self.direction * np.where(by_target, self.grip_travel, 0.0)
        targets = np.where(by_target, np.where(self.direction > 0, np.minimum(pushed, self.closed_limit),
                                               np.maximum(pushed, self.closed_limit)), targets)
        return Hold(targets, grip, by_velocity, np.where(by_velocity, speeds, 0.0))


def make_controller(hand, caps: np.ndarray, speed_scale: float = 1.0, **kwargs) -> ClosingController:
    """The physics controller of ``hand``, following the rule its sidecar names.

    Raises
    ------
    graspqm.errors.InputError
        Unknown strategy name, or joints that cannot carry it out.
    """
    return ClosingController(hand, caps, speed_scale, **kwargs)
