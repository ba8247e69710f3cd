"""The candidate sampler's settings: :class:`SamplerParams` and its reading of the config's ``candidates`` section."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from ..config import parse_section, setting
from .closing import TOUCH_TOL


@dataclass(frozen=True)
class SamplerParams:
    """Sampler settings (metres; the config gives the lengths in millimetres, ``*_mm`` keys: the
    fields declared with ``unit="mm"``; the two ``*_deg`` fields are degrees in both).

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
    power_approach_spread_deg : float
        Power approaches within this (deg) of straight down (90: the whole half-space the table
        leaves free; a hand whose fingers are longer than the objects are tall wraps them from above).
    power_min_fingers : int
        A power candidate needs this many fingers touching besides the palm side (the fingers wrap).
    power_opposition_deg : float
        A power candidate needs two fingers whose contact normals, seen along the approach, are
        at least this far apart (deg; the fingers squeeze from opposite sides; 0: any).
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
        for (or, where the open hand does not clear that one, of the first pose whose table
        it clears), as at the object (the physics' fingers stall there); a candidate a table
        stopped is feasible in that pose only. Off: only the object stops them and a finger
        that would pass under the table makes the pose infeasible.
    free_redraws : int
        A line on which the open hand meets the table in every stable pose, or misses the
        object, is drawn again (same family) up to this many times before it counts as an
        attempt (0: never).
    retire_after : int
        A family that has accepted nothing after this many of its attempts on an object is no
        longer drawn there; its share goes to the others (warned, and counted in the summary as
        ``retired``; 0: never).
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

    n_accepted: int = setting(100, low=1)
    max_attempts: int | None = setting(None, low=1)
    surface_fraction: float = setting(0.5, high=1.0)
    n_rolls: int = 12
    standoff: float = setting(0.05, unit="mm")
    backoff_min: float = setting(0.002, unit="mm")
    backoff_max: float = setting(0.02, unit="mm")
    families: dict | None = None
    power_offset: float = 0.1
    power_approach_spread_deg: float = setting(90.0, high=90.0)
    power_min_fingers: int = setting(2, low=0)
    power_opposition_deg: float = setting(120.0, high=180.0)
    power_roll_sigma_deg: float = 10.0
    pair_mu: float = 0.5
    pair_depth_tol: float = setting(0.01, unit="mm")
    pair_approach_spread_deg: float = setting(60.0, high=90.0)
    pair_margin: float = setting(0.01, unit="mm")
    free_redraws: int = 8
    retire_after: int = setting(500, low=0)
    table_stops_fingers: bool = True
    sphere_offset: float = 0.3
    touch_tol: float = setting(TOUCH_TOL, unit="mm", positive=True)
    contact_tol: float = setting(1e-3, unit="mm", positive=True)
    max_penetration: float = setting(1e-3, unit="mm")
    table_clearance: float = setting(1e-3, unit="mm")
    merge_radius: float = setting(3e-3, unit="mm")
    require_feasible: bool = True

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any] | None, source: str | None = None) -> "SamplerParams":
        """From the config's ``candidates`` section (:func:`graspqm.config.parse_section`; ``*_mm`` keys
        for the lengths), plus ``pair_mu``, which the workflow adds from ``metrics.mu``.

        Raises
        ------
        InputError
            Unknown key, or a value of the wrong type or out of its bounds.
        """
        return parse_section(cls, cfg, "candidates", source)
