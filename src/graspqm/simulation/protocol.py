"""The simulated protocol's parameters, outcomes and failure modes.

Every number of the protocol lives in :class:`Protocol`; the workflow passes the
config's ``simulation.protocol`` section as a plain dict (:meth:`Protocol.from_dict`),
in the config's units (degrees, millimetres where people write them), converted here.
What each threshold is for, and why it has its value, is in ``docs/simulation.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from ..config import parse_section, setting, to_config
from ..outcomes import (  # noqa: F401  (the protocol's vocabulary, named here too)
    ALWAYS_EXCLUDED,
    EXCLUDED_MODES,
    EXCLUSION_POLICIES,
    FAILURE_MODES,
    OUTCOMES,
    PHASES,
    RUN_ON_MODES,
    UNSTABLE_MODES,
    policy_outcome,
)

DEG = math.pi / 180.0


@dataclass(frozen=True)
class Protocol:
    """Parameters of one simulated execution (SI units inside).

    Built with :meth:`from_dict` from the config (keys below; a field declared with a
    ``unit`` is read in that unit under its key with the unit's suffix, ``*_deg``, ``*_mm``);
    every number is non-negative, and every field has the default of the study.
    """

    time_step_hz: float = setting(240.0, positive=True)  # physics rate (1/s); pybullet's default 1/240 s step
    solver_iterations: int = setting(100, positive=True)  # converged: 50 under-resolves Barrett grips (docs/simulation.md, "The world")
    control_every: int = setting(4, positive=True)  # physics steps per controller/monitor update (60 Hz at 240 Hz)
    settle_seconds: float = 0.5         # object settling in each stable pose, once per shard
    rest_check_seconds: float = 0.05    # per trial, before the approach: the object must stay put
    rest_speed: float = 0.01            # m/s: below this the object is at rest
    rest_tilt: float = setting(5.0 * DEG, unit="deg")  # settled orientation within this of the stable pose
    approach_speed: float = setting(0.1, positive=True)  # m/s, along the approach axis
    approach_contact_margin: float = 0.005  # m: hand-object contact allowed only this close to the grasp pose
    approach_move_tol: float = 0.005    # m: object moved more than this on the approach = approach_collision
    approach_rot_tol: float = setting(5.0 * DEG, unit="deg")
    approach_settle_seconds: float = 0.05   # let the hand converge on the grasp pose
    approach_clearance: float = setting(0.003, unit="mm")  # m (config: approach_clearance_mm): the approach's physics starts where the
                                        # hand first comes this close to the object or table (0: the whole path)
    close_speed_scale: float = setting(1.0, positive=True)  # fraction of each joint's URDF velocity limit used to close
    close_timeout: float = 3.0          # s: closing stops here even if a finger never reached its threshold
    topple_drop: float = 0.2            # centre of mass lower than rest by this fraction of its rest height while
                                        # closing = the object fell over (dropped_while_closing); rolling is not falling
    close_control_every: int = setting(1, positive=True)  # physics steps per closing-controller tick (touches seen every step)
    close_slow_zone: float = setting(0.01, unit="mm")  # m (config: close_slow_zone_mm): a finger this close to the object slows ...
    close_creep: float = 0.1            # ... down to this fraction of its speed at the touch tolerance
    grip_travel: float = setting(3.0 * DEG, unit="deg", inf=True)  # rad (config: grip_travel_deg): a gripping joint's target this far past
                                        # where it stopped, pressing with its cap (.inf: velocity control, unbounded)
    grip_travel_m: float = setting(0.003, unit="mm", inf=True)  # m (config: grip_travel_mm): the same for prismatic joints
    squeeze_seconds: float = 0.25       # the hold's grip force builds up before the lift
    position_gain: float = 1.0          # joint position controller gain: 1 saturates at the cap when blocked
    friction_anchor: bool = True        # pybullet friction anchors: no creep of a held object
    rigid_object: bool = True           # the object as a Bullet rigid body, not a one-link multibody: its contacts
                                        # take the cheaper rigid-body solver path (docs/simulation.md, "The world")
    object_damping: float = 0.04        # linear and angular damping of a rigid object: Bullet's multibody default
    grip_scale: float = setting(1.0, positive=True)  # multiplies every joint's force/torque cap (1 = the real hand's)
    lift_height: float = 0.15           # m (paper: 15 cm for small/medium objects)
    lift_height_large: float = 0.25     # m (paper: 25 cm for large objects)
    large_object_extent: float = 0.2    # m: largest extent above which the object is large
    lift_speed: float = setting(0.1, positive=True)  # m/s, mean speed of a minimum-jerk lift
    hold_seconds: float = 3.0           # s (paper: 3 s)
    lifted_fraction: float = 0.5        # the object must rise by this fraction of the lift to be lifted
    hand_force: float = setting(1000.0, positive=True)  # N (and N*m): cap of the constraint that carries the hand (the arm)
    table_friction: float = 0.5         # object-table friction coefficient
    lost_seconds: float = 0.1           # s without hand contact after which the object is out of the hand
    early_exit: bool = True             # stop a trial as soon as its outcome is settled
    hold_settled_seconds: float = 0.5   # early exit in the hold: the object still in the palm frame this long ...
    hold_settled_m: float = setting(0.0005, unit="mm")  # ... within this (m, config: hold_settled_mm) ...
    hold_settled: float = setting(0.5 * DEG, unit="deg")  # ... and this (rad; config: hold_settled_deg), the joints within it too
    run_on_collisions: bool = True      # a noisy trial runs on through an approach/table collision (final_outcome)
    tilt_speed: float = setting(90.0 * DEG, unit="deg", positive=True)  # rad/s (config: tilt_speed_deg): the palm's turn of the gravity tilt ...
    tilt_settle_seconds: float = 0.0    # ... then this long before the hold's clock starts (0: the settled-hold test waits for rest)
    max_speed: float = 20.0             # m/s: faster = unstable_simulation (runaway)
    max_spin: float = 500.0             # rad/s
    max_penetration: float = 0.01       # m: deeper contact = unstable_simulation
    workspace_radius: float = 1.0       # m from the object's rest position

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None, source: str | None = None) -> "Protocol":
        """Protocol from the config's ``simulation.protocol`` (:func:`graspqm.config.parse_section`).

        Raises
        ------
        InputError
            Unknown key, or a value that is not a non-negative number (positive where the
            field says so) or a boolean where one is needed.
        """
        return parse_section(cls, d, "protocol", source)

    def to_config(self) -> dict[str, Any]:
        """The inverse of :meth:`from_dict`: config keys and units."""
        return to_config(self)

    @property
    def dt(self) -> float:
        """Physics time step (s)."""
        return 1.0 / self.time_step_hz

    def steps(self, seconds: float) -> int:
        """Whole number of physics steps covering ``seconds`` (at least 0)."""
        return max(0, int(math.ceil(seconds * self.time_step_hz - 1e-9)))

    def lift_height_for(self, largest_extent: float) -> float:
        """The paper's lift: 15 cm, or 25 cm for objects larger than ``large_object_extent``."""
        return self.lift_height_large if largest_extent > self.large_object_extent else self.lift_height
