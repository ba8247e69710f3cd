"""The candidate sampler's settings: :class:`SamplerParams` and its reading of the config's ``candidates`` section."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from .closing import TOUCH_TOL


@dataclass(frozen=True)
class SamplerParams:
    """Sampler settings (metres, radians; the config gives degrees and millimetres).

    Attributes
    ----------
    n_accepted : int
        Accepted candidates wanted per hand x object.
    max_attempts : int or None
        Attempts (accepted + rejected) before giving up; default 20 x ``n_accepted``.
    surface_fraction : float
        Share of approach lines through a surface sample (the rest: sphere directions).
    n_rolls : int
        Roll angles about the approach axis, evenly spaced over a turn (0: continuous).
    standoff : float
        Pre-grasp distance back along the approach (m).
    backoff_min, backoff_max : float
        Precision family: after the first touch the hand backs off uniformly in
        [backoff_min, backoff_max] (m), so its fingertips, not its palm, make the grasp.
    families : dict of str to float, optional
        Share of attempts per grasp family (:data:`graspqm.planning.families.FAMILIES`); None: the
        hand's own (sidecar ``families``).
    power_offset : float
        Power lines pass the centre of mass at up to this fraction of rho, sideways.
    power_roll_sigma_deg : float
        Spread (deg) of the power roll about the one that puts the hand's opposition axis
        across the object's narrowest width.
    pair_mu : float
        Friction coefficient of the antipodal pair test (the metrics' ``mu``).
    pair_depth_tol : float
        Antipodal: a touch this much (m) before the fingertip pads reach the pair still
        counts; earlier, the attempt is rejected (``family_not_met``).
    table_stops_fingers : bool
        While closing, a finger link stops at the table of the pose the attempt was drawn
        for, as at the object (the physics' fingers stall there); off: only the object stops
        them and a finger that would pass under the table makes the pose infeasible.
    free_redraws : int
        A line on which the open hand meets the table in every stable pose, or misses the
        object, is drawn again (same family) up to this many times before it counts as an
        attempt (0: never).
    pair_margin : float
        Antipodal: the hand pre-closes to between this and this + 20 mm (m) wider than the pair.
    pair_approach_spread_deg : float
        Antipodal approaches turn about the pair's axis up to this (deg) either side of the
        most downward one.
    sphere_offset : float
        Sphere lines pass the centre of mass at up to this fraction of rho, sideways.
    touch_tol : float
        A link this close (m) to the object stops moving (approach and closing).
    contact_tol : float
        A link this close (m) to the object at the end is in contact.
    max_penetration : float
        Reject a candidate whose links penetrate the object deeper than this (m).
    table_clearance : float
        A pose is feasible when every hand vertex stays this far above the table (m).
    merge_radius : float
        Contacts of one link closer than this (m) are merged.
    require_feasible : bool
        Reject a candidate that is infeasible in every stable pose (the paper selected
        only feasible candidates); such a candidate would give only excluded executions.
    """

    n_accepted: int = 100
    max_attempts: int | None = None
    surface_fraction: float = 0.5
    n_rolls: int = 12
    standoff: float = 0.05
    backoff_min: float = 0.002
    backoff_max: float = 0.02
    families: dict | None = None
    power_offset: float = 0.1
    power_roll_sigma_deg: float = 10.0
    pair_mu: float = 0.5
    pair_depth_tol: float = 0.01
    pair_approach_spread_deg: float = 60.0
    pair_margin: float = 0.01
    free_redraws: int = 8
    table_stops_fingers: bool = True
    sphere_offset: float = 0.3
    touch_tol: float = TOUCH_TOL
    contact_tol: float = 1e-3
    max_penetration: float = 1e-3
    table_clearance: float = 1e-3
    merge_radius: float = 3e-3
    require_feasible: bool = True

    @classmethod
    def from_config(cls, cfg: dict | None) -> "SamplerParams":
        """From the config's ``candidates`` section (degrees / millimetres where it says so)."""
        cfg = dict(cfg or {})
        mm = {"standoff_mm": "standoff", "backoff_min_mm": "backoff_min", "backoff_max_mm": "backoff_max",
              "pair_depth_tol_mm": "pair_depth_tol", "pair_margin_mm": "pair_margin", "touch_tol_mm": "touch_tol",
              "contact_tol_mm": "contact_tol", "max_penetration_mm": "max_penetration",
              "table_clearance_mm": "table_clearance", "merge_radius_mm": "merge_radius"}
        kw = {}
        for k, v in cfg.items():
            if k in mm:
                kw[mm[k]] = float(v) * 1e-3
            elif k in cls.__dataclass_fields__:
                kw[k] = v
            else:
                raise InputError(None, f"unknown key; expected one of {sorted(set(mm) | set(cls.__dataclass_fields__))}",
                                 f"candidates.{k}")
        return cls(**kw)
