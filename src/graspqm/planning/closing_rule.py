"""One closing rule per hand, followed by the kinematic planner and by the physics.

A hand's controller decides which joints move while the hand closes and what each
joint does once the hand has closed. That decision is written here once, per
strategy named in the hand's sidecar (``closing.strategy``), and both closers follow
it: the kinematic planner (:mod:`graspqm.planning.closing`, links touching a fixed object
within a tolerance) and the physics controller (:mod:`graspqm.simulation.controller`,
links touching a movable object in pybullet). ``docs/simulation.md`` ("One closing
rule") says where the two can still differ and how far they do.

The module sits in :mod:`graspqm.planning` beside the planner's closing, but it is not
the planner's alone: the physics controller (:mod:`graspqm.simulation.controller`) and
the hand model (:mod:`graspqm.hands`, checking a sidecar's strategy) import it too.

The rule, per finger (joints and links base -> tip):

- While closing, every joint of a finger moves at its signed rate per unit of the
  closing parameter (:meth:`ClosingRule.rates`).
- When link ``k`` touches the object, every joint that moves link ``k`` *into* the
  object stops: moving it further would push the link into the object
  (:meth:`ClosingRule.touch`). A joint whose motion carries the touching point out of
  the object or along its surface (:func:`pressing_joints`: the point's velocity from
  that joint alone has no component along the inward normal) is not resisted there and
  goes on: a fingertip that grazes past an edge keeps curling, in the planner as in
  the physics, where it would otherwise slide off in the hold.
  A joint whose link is resisted without a seen touch (its torque reaches the strain
  threshold) counts as a touch of its child link (:meth:`ClosingRule.stall`).
- A joint at its closing limit stops.
- Once every finger has stopped, each closing joint holds as the real hand holds
  (:attr:`ClosingRule.hold`): ``lock`` = a stiff position hold where it stopped, no
  extra travel; ``grip`` = torque toward closing at the joint's force cap (velocity
  control with a force cap).

The three strategies:

``breakaway`` (Barrett BH8, TorqueSwitch)
    One motor per finger drives the proximal joint and, coupled (distal = ratio x
    proximal + offset), the distal joint. A touch on either link stops the proximal
    (the clutch breaks away and the proximal stays where it is); the distal goes on
    alone until its own link touches where the distal's turn presses it into the
    object, when the motor stalls. A proximal touch leaves
    the distal closing; a distal touch stops both. Hold: proximal ``lock`` (the clutch
    keeps it), distal ``grip`` at the stall torque.
``tactile_stop`` (Schunk SDH)
    Every joint its own motor, all at the same speed. A link's touch stops its joint
    and the joints before it in the finger; the joints after it go on. Hold: every
    closing joint ``grip`` at its grip torque.
``parallel_jaw``
    The pads close along prismatic joints at their coupled rates; a pad that touches
    stops. Hold: ``grip`` at the grip force.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: A finger joint's hold once the hand has closed.
HOLD_MODES = ("lock", "grip")

#: A joint presses a touching point into the object when the cosine between the point's
#: velocity from that joint alone and the inward normal exceeds this: 0, any inward
#: component at all. Motion along the surface or away from it meets no resistance there.
PRESS_COS = 0.0


def pressing_joints(velocities, normal) -> np.ndarray:
    """Which joints push a touching point into the object.

    Parameters
    ----------
    velocities : (m, 3) float
        The point's velocity from each joint alone, at its closing rate (any frame).
    normal : (3,) float
        The contact's normal pointing into the object, same frame.

    Returns
    -------
    (m,) bool
        True where the cosine between the velocity and the normal exceeds
        :data:`PRESS_COS`; False for a joint that does not move the point.
    """
    v = np.asarray(velocities, dtype=float).reshape(-1, 3)
    n = np.asarray(normal, dtype=float)
    speed = np.linalg.norm(v, axis=1)
    along = v @ n / max(float(np.linalg.norm(n)), 1e-300)
    return (speed > 1e-12) & (along > PRESS_COS * speed)


@dataclass(frozen=True)
class FingerLayout:
    """One finger as the rule sees it.

    Attributes
    ----------
    name : str
    q_index : (m,) int
        The finger's joints (columns of q), base -> tip.
    links : tuple of str, (n_l,)
        The finger's links, base -> tip.
    moves : (n_l, m) bool
        ``moves[k, i]``: joint i moves link k.
    child_link : (m,) int
        Each joint's child link as an index into ``links`` (-1 when not a finger link).
    rates : (m,) float
        Signed joint speed per unit of the closing parameter (the sign closes).
    hold : tuple of str, (m,)
        Each joint's hold, one of :data:`HOLD_MODES`.
    """

    name: str
    q_index: np.ndarray
    links: tuple
    moves: np.ndarray
    child_link: np.ndarray
    rates: np.ndarray
    hold: tuple


def ancestor_joints(hand, link: str) -> list:
    """URDF joints from the root down to ``link`` (root first)."""
    by_child = {j.child: j for j in hand.urdf.joints}
    chain = []
    while link in by_child:
        chain.append(by_child[link])
        link = by_child[link].parent
    return chain[::-1]


class ClosingRule:
    """The closing rule of one hand; subclasses set the rates, the holds and what they need.

    Parameters
    ----------
    hand : graspqm.hands.HandModel

    Raises
    ------
    InputError
        The hand's joints cannot carry out the strategy (names the sidecar and key).
    """

    name = "base"

    def __init__(self, hand):
        self.hand = hand
        self.validate(hand)
        self.fingers = [self._layout(f) for f in hand.fingers.values()]
        self.link_order = [ln for f in self.fingers for ln in f.links]

    # --- what a strategy decides ----------------------------------------------
    def validate(self, hand) -> None:
        """Refuse a hand this strategy cannot drive (an :class:`InputError` naming the key)."""

    def joint_rates(self, finger) -> np.ndarray:
        """(m,) signed speed of each finger joint per unit closing parameter.

        Default: each joint at its coupling ratio in its DOF's closing direction."""
        return np.array([self._dof_of(jn).joints[jn][0] * self._dof_of(jn).close_direction
                         for jn in finger.joints], dtype=float)

    def joint_holds(self, finger) -> tuple:
        """Each finger joint's hold (default: every joint grips)."""
        return tuple("grip" for _ in finger.joints)

    # --- the rule -------------------------------------------------------------
    def start(self, room: list[np.ndarray]) -> list[np.ndarray]:
        """Active joints at the start: those with a rate and ``room`` (per finger, (m,) float >= 0) to close."""
        return [(f.rates != 0) & (np.asarray(r, dtype=float) > 1e-12) for f, r in zip(self.fingers, room)]

    def touch(self, f: int, k: int, active: np.ndarray, pressing: np.ndarray | None = None) -> np.ndarray:
        """Joints of finger ``f`` still moving after its link ``k`` touched: (m,) bool.

        ``pressing`` ((m,) bool, :func:`pressing_joints`): the joints whose motion pushes the
        touching point into the object; only those of them that move link ``k`` stop. None:
        every joint moving link ``k`` counts as pressing (a touch whose point and normal are
        not known, or a stall)."""
        stop = self.fingers[f].moves[k]
        if pressing is not None:
            stop = stop & np.asarray(pressing, dtype=bool)
        return active & ~stop

    def holds(self, f: int, touched: np.ndarray) -> tuple:
        """Each joint's hold of finger ``f`` once closed, given which of its links touched ((n_l,) bool).

        Default: a joint whose own link touched grips, the others lock."""
        fl = self.fingers[f]
        return tuple("grip" if k >= 0 and touched[k] else "lock" for k in fl.child_link)

    def stall(self, f: int, i: int, active: np.ndarray) -> np.ndarray:
        """Joints still moving after joint ``i`` of finger ``f`` stalled: a touch of its child link."""
        k = int(self.fingers[f].child_link[i])
        if k < 0:
            out = active.copy()
            out[i] = False
            return out
        return self.touch(f, k, active)

    # --- shared machinery -----------------------------------------------------
    def _dof_of(self, joint: str):
        return next(d for d in self.hand.dofs if joint in d.joints)

    def _layout(self, finger) -> FingerLayout:
        names = self.hand.joint_names
        q_index = np.array([names.index(j) for j in finger.joints], dtype=int)
        moves = np.zeros((len(finger.links), len(finger.joints)), dtype=bool)
        for k, ln in enumerate(finger.links):
            path = {j.name for j in ancestor_joints(self.hand, ln)}
            moves[k] = [jn in path for jn in finger.joints]
        child = np.array([finger.links.index(self.hand.joint(jn).child) if self.hand.joint(jn).child in finger.links
                          else -1 for jn in finger.joints], dtype=int)
        return FingerLayout(finger.name, q_index, tuple(finger.links), moves, child,
                            np.asarray(self.joint_rates(finger), dtype=float), tuple(self.joint_holds(finger)))

    def _refuse(self, message: str, key: str) -> None:
        raise InputError(getattr(self.hand, "sidecar_path", None), f"closing strategy {self.name!r}: {message}", key)


class Breakaway(ClosingRule):
    """Barrett TorqueSwitch: a touch on either link locks the proximal, the distal closes until it touches."""

    name = "breakaway"

    def validate(self, hand) -> None:
        for fn, f in hand.fingers.items():
            if len(f.dofs) != 1 or len(f.joints) < 2:
                raise InputError(hand.sidecar_path, f"closing strategy 'breakaway': finger {fn} needs one close DOF "
                                 f"driving a proximal and a distal joint (has {len(f.dofs)} DOFs, "
                                 f"{len(f.joints)} joints)", f"fingers.{fn}")
            d = next(x for x in hand.dofs if x.name == f.dofs[0])
            if any(jn not in d.joints for jn in f.joints):
                raise InputError(hand.sidecar_path, f"closing strategy 'breakaway': every joint of finger {fn} must "
                                 f"be coupled to DOF {d.name}", f"dofs.{d.name}.joints")

    def touch(self, f, k, active, pressing=None):
        out = super().touch(f, k, active, pressing)
        out[0] = False  # the clutch breaks away on any touched link: the proximal stays where it is
        return out

    def joint_holds(self, finger):
        return ("lock",) + tuple("grip" for _ in finger.joints[1:])

    def holds(self, f, touched):
        return self.fingers[f].hold


class TactileStop(ClosingRule):
    """SDH: every joint its own motor at the same speed; a touching link stops its joint and those before it."""

    name = "tactile_stop"

    def validate(self, hand) -> None:
        for fn, f in hand.fingers.items():
            for jn in f.joints:
                d = next(x for x in hand.dofs if jn in x.joints)
                if len([j for j in d.joints if j in f.joints]) != 1:
                    raise InputError(hand.sidecar_path, f"closing strategy 'tactile_stop': joint {jn} of finger {fn} "
                                     f"needs a motor of its own, but DOF {d.name} drives "
                                     f"{sorted(j for j in d.joints if j in f.joints)}", f"dofs.{d.name}.joints")

    def joint_rates(self, finger):
        return np.array([np.sign(self._dof_of(jn).joints[jn][0]) * self._dof_of(jn).close_direction
                         for jn in finger.joints], dtype=float)


class ParallelJaw(ClosingRule):
    """Parallel jaw: the pads close along prismatic joints until they touch, then grip."""

    name = "parallel_jaw"

    def validate(self, hand) -> None:
        for fn, f in hand.fingers.items():
            for jn in f.joints:
                if hand.joint(jn).type != "prismatic":
                    raise InputError(hand.sidecar_path, f"closing strategy 'parallel_jaw': joint {jn} of finger {fn} "
                                     f"is {hand.joint(jn).type}; a jaw's pads slide on prismatic joints",
                                     f"fingers.{fn}.joints")


#: Closing rules by the sidecar's ``closing.strategy`` name.
RULES: dict[str, type[ClosingRule]] = {cls.name: cls for cls in (Breakaway, TactileStop, ParallelJaw)}


def make_rule(hand) -> ClosingRule:
    """The closing rule the hand's sidecar names (``closing.strategy``).

    Raises
    ------
    InputError
        Unknown strategy, or joints that cannot carry it out (naming the sidecar and key).
    """
    name = hand.closing.strategy
    if name not in RULES:
        raise InputError(getattr(hand, "sidecar_path", None),
                         f"unknown closing strategy {name!r}; expected one of {sorted(RULES)}", "closing.strategy")
    return RULES[name](hand)
