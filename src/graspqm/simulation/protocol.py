"""The simulated protocol's parameters, outcomes and failure modes.

Every number of the protocol lives in :class:`Protocol`; the workflow passes the
config's ``simulation.protocol`` section as a plain dict (:meth:`Protocol.from_dict`),
in the config's units (degrees, millimetres where people write them), converted here.
What each threshold is for, and why it has its value, is in ``docs/simulation.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

from ..errors import InputError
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

    Built with :meth:`from_dict` from the config (keys below, config units in the
    key names: ``*_deg``, ``*_mm``); every field has the default of the study.
    """

    time_step_hz: float = 240.0         # physics rate (1/s); pybullet's default 1/240 s step
    solver_iterations: int = 50         # pybullet's default; < ~20 lets held objects slip (docs/simulation.md, "The world")
    control_every: int = 4              # physics steps per controller/monitor update (60 Hz at 240 Hz)
    settle_seconds: float = 0.5         # object settling in each stable pose, once per shard
    rest_check_seconds: float = 0.05    # per trial, before the approach: the object must stay put
    rest_speed: float = 0.01            # m/s: below this the object is at rest
    rest_tilt: float = 5.0 * DEG        # settled orientation within this of the stable pose
    approach_speed: float = 0.1         # m/s, along the approach axis
    approach_contact_margin: float = 0.005  # m: hand-object contact allowed only this close to the grasp pose
    approach_move_tol: float = 0.005    # m: object moved more than this on the approach = approach_collision
    approach_rot_tol: float = 5.0 * DEG
    approach_settle_seconds: float = 0.05   # let the hand converge on the grasp pose
    approach_clearance: float = 0.003   # m (config: approach_clearance_mm): the approach's physics starts where the
                                        # hand first comes this close to the object or table (0: the whole path)
    close_speed_scale: float = 1.0      # fraction of each joint's URDF velocity limit used to close
    close_timeout: float = 3.0          # s: closing stops here even if a finger never reached its threshold
    topple_drop: float = 0.2            # centre of mass lower than rest by this fraction of its rest height while
                                        # closing = the object fell over (dropped_while_closing); rolling is not falling
    close_control_every: int = 1        # physics steps per closing-controller tick (touches seen every step)
    close_slow_zone: float = 0.01       # m (config: close_slow_zone_mm): a finger this close to the object slows ...
    close_creep: float = 0.1            # ... down to this fraction of its speed at the touch tolerance
    grip_travel: float = 3.0 * DEG      # rad (config: grip_travel_deg): a gripping joint's target this far past
                                        # where it stopped, pressing with its cap (.inf: velocity control, unbounded)
    grip_travel_m: float = 0.003        # m (config: grip_travel_mm): the same for prismatic joints
    squeeze_seconds: float = 0.25       # the hold's grip force builds up before the lift
    position_gain: float = 1.0          # joint position controller gain: 1 saturates at the cap when blocked
    friction_anchor: bool = True        # pybullet friction anchors: no creep of a held object
    grip_scale: float = 1.0             # multiplies every joint's force/torque cap (1 = the real hand's)
    lift_height: float = 0.15           # m (paper: 15 cm for small/medium objects)
    lift_height_large: float = 0.25     # m (paper: 25 cm for large objects)
    large_object_extent: float = 0.2    # m: largest extent above which the object is large
    lift_speed: float = 0.1             # m/s, mean speed of a minimum-jerk lift
    hold_seconds: float = 3.0           # s (paper: 3 s)
    lifted_fraction: float = 0.5        # the object must rise by this fraction of the lift to be lifted
    hand_force: float = 1000.0          # N (and N*m): cap of the constraint that carries the hand (the arm)
    table_friction: float = 0.5         # object-table friction coefficient
    lost_seconds: float = 0.1           # s without hand contact after which the object is out of the hand
    early_exit: bool = True             # stop a trial as soon as its outcome is settled
    hold_settled_seconds: float = 0.5   # early exit in the hold: the object still in the palm frame this long ...
    hold_settled_m: float = 0.0005      # ... within this (m, config: hold_settled_mm) ...
    hold_settled: float = 0.5 * DEG     # ... and this (rad; config: hold_settled_deg), the joints within it too
    run_on_collisions: bool = True      # a noisy trial runs on through an approach/table collision (final_outcome)
    tilt_speed: float = 90.0 * DEG      # rad/s (config: tilt_speed_deg): the palm's turn of the gravity tilt ...
    tilt_settle_seconds: float = 0.0    # ... then this long before the hold's clock starts (0: the settled-hold test waits for rest)
    max_speed: float = 20.0             # m/s: faster = unstable_simulation (runaway)
    max_spin: float = 500.0             # rad/s
    max_penetration: float = 0.01       # m: deeper contact = unstable_simulation
    workspace_radius: float = 1.0       # m from the object's rest position

    _DEG_KEYS = ("rest_tilt", "approach_rot_tol", "hold_settled", "grip_travel", "tilt_speed")
    _MM_KEYS = ("close_slow_zone", "hold_settled_m", "grip_travel_m", "approach_clearance")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None, source: str | None = None) -> "Protocol":
        """Protocol from a config mapping; ``*_deg`` keys for angles, ``*_mm`` keys for short lengths.

        Raises
        ------
        InputError
            Unknown key, or a value that is not a positive number where one is needed.
        """
        keys = cls.config_keys()
        kwargs: dict[str, Any] = {}
        for key, value in dict(d or {}).items():
            if key not in keys:
                raise InputError(source, f"unknown protocol key; known: {sorted(keys)}", key=f"protocol.{key}")
            name, factor = keys[key]
            if name in ("early_exit", "friction_anchor", "run_on_collisions"):
                if not isinstance(value, bool):
                    raise InputError(source, f"expected true or false, got {value!r}", key=f"protocol.{key}")
                kwargs[name] = value
                continue
            finite_or_inf = math.isfinite(value) or (name in ("grip_travel", "grip_travel_m") and value == math.inf) \
                if isinstance(value, (int, float)) and not isinstance(value, bool) else False
            if not finite_or_inf or value < 0:
                raise InputError(source, f"expected a non-negative number, got {value!r}", key=f"protocol.{key}")
            kwargs[name] = value * factor
        for name in ("time_step_hz", "solver_iterations", "control_every", "approach_speed", "lift_speed",
                     "close_speed_scale", "hand_force", "grip_scale", "close_control_every", "tilt_speed"):
            if name in kwargs and kwargs[name] <= 0:
                raise InputError(source, f"must be positive, got {kwargs[name]!r}", key=f"protocol.{name}")
        for name in ("solver_iterations", "control_every", "close_control_every"):
            if name in kwargs:
                if kwargs[name] != int(kwargs[name]):
                    raise InputError(source, f"expected an integer, got {kwargs[name]!r}", key=f"protocol.{name}")
                kwargs[name] = int(kwargs[name])
        return cls(**kwargs)

    @classmethod
    def config_keys(cls) -> dict[str, tuple[str, float]]:
        """Config key -> (field, factor to SI): angles as ``*_deg``, lengths in :attr:`_MM_KEYS` as ``*_mm``."""
        out = {}
        for f in fields(cls):
            if f.name in cls._DEG_KEYS:
                out[f"{f.name}_deg"] = (f.name, DEG)
            elif f.name in cls._MM_KEYS:
                out[(f.name[:-2] if f.name.endswith("_m") else f.name) + "_mm"] = (f.name, 1e-3)
            else:
                out[f.name] = (f.name, 1.0)
        return out

    def to_config(self) -> dict[str, Any]:
        """The inverse of :meth:`from_dict`: config keys and units."""
        return {k: (getattr(self, n) / fac if fac != 1.0 else getattr(self, n))
                for k, (n, fac) in self.config_keys().items()}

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
