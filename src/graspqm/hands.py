"""Hand models: a URDF plus a sidecar YAML (actuation, closing, fingers, preshapes).

``load_hand(sidecar)`` reads ``config/hands/{hand}/hand.yaml`` and the URDF it names
and returns a checked :class:`HandModel`. Any URDF works, including one whose collision
geometry is meshes (file names relative to the URDF; ``package://`` is resolved
relative to the URDF's folder). The sidecar schema is documented in
``config/hands/README.md`` and ``docs/hands.md``.

Actuation: the hand's movable joints ``q`` (n_q,) follow its actuated DOFs ``a``
(n_a,) through ``q = C a + b``, with ``C`` (n_q, n_a) and ``b`` (n_q,) built from the
sidecar's ``dofs`` (each joint driven by exactly one DOF; URDF ``<mimic>`` joints not
listed in the sidecar follow their leader's DOF).
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .io import read_yaml
from .planning.closing_rule import RULES, make_rule
from .planning.families import FAMILIES
from .urdf import MOVABLE, Joint, ancestors, collision_mesh, parse_urdf

log = logging.getLogger(__name__)

#: closing strategies a sidecar may name: the closing rules (graspqm.planning.closing_rule.RULES)
STRATEGIES = tuple(RULES)
ROLES = ("preshape", "close")
_UNITS = {"deg": math.pi / 180.0, "mm": 1e-3}  # config unit -> internal factor
_TOL = 1e-5  # rad or m: URDFs round limits (ours to 1e-9), so a 90 deg preshape may sit just past 1.570796


# --------------------------------------------------------------------------- model


@dataclass(frozen=True)
class Dof:
    """An actuated DOF: ``joints`` maps a joint to (ratio, offset), q = ratio * a + offset.

    ``open`` (rad or m) is where closing starts, ``close_direction`` the sign of ``a``
    that closes; ``max_effort`` (N*m or N) and ``strain_threshold`` (same unit) are
    the closing controller's torque and its contact-detection threshold.
    """

    name: str
    role: str
    joints: dict[str, tuple[float, float]]
    open: float | None = None
    close_direction: int = 1
    max_effort: float | None = None
    strain_threshold: float | None = None
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Finger:
    """A closing finger: its DOFs, joints and links (base -> tip, the closing order)."""

    name: str
    dofs: tuple[str, ...]
    joints: tuple[str, ...]
    links: tuple[str, ...]


@dataclass(frozen=True)
class GraspFamily:
    """A grasp family the hand does (sidecar ``families``; docs/candidates.md, "Grasp families"):
    its default share of the planner's attempts and, for ``power``, the close DOFs' values (rad or m)
    the hand opens to before the approach, where they differ from their ``open_deg``, and the links
    whose contact makes a grasp a power grasp (``palm_links``; empty: the palm link alone)."""

    name: str
    share: float
    open: dict = field(default_factory=dict)
    palm_links: tuple = ()


@dataclass(frozen=True)
class Closing:
    """Closing strategy and its kinematic step (rad for revolute DOFs, m for prismatic)."""

    strategy: str
    step_rad: float
    step_m: float
    params: dict = field(default_factory=dict)


class HandModel:
    """A checked hand: URDF kinematics and geometry plus the sidecar's actuation.

    Attributes
    ----------
    name : str
    sidecar_path, urdf_path : Path
    urdf : Urdf
    palm_link : str
    approach_axis : (3,) float, unit, palm frame
    closing : Closing
    dofs : tuple of Dof, the actuated DOFs in order
    fingers : dict[str, Finger]
    contact_links : tuple of str
    preshapes : dict[str, (k,) float], preshape DOF name -> grid of values (rad or m)
    grip : dict, the real hand's specification (as written in the sidecar)
    families : dict[str, GraspFamily], the grasp families the hand does (default: precision only)
    """

    def __init__(self, *, name, sidecar_path, urdf, palm_link, approach_axis, closing, dofs, fingers,
                 contact_links, preshapes, grip, raw_sidecar=None, apertures=(0.0,), families=None):
        self.name = name
        self.families = dict(families) if families else {"precision": GraspFamily("precision", 1.0)}
        #: Pre-grasp apertures (sidecar ``preshapes.aperture``): fractions of each close DOF's
        #: travel, from its open value toward its closing limit, already closed at the pre-grasp.
        self.apertures = np.asarray(apertures, dtype=float)
        self.sidecar_path = Path(sidecar_path)
        self.urdf = urdf
        self.urdf_path = urdf.path
        self.palm_link = palm_link
        self.approach_axis = np.asarray(approach_axis, dtype=float)
        self.closing = closing
        self.dofs = tuple(dofs)
        self.fingers = dict(fingers)
        self.contact_links = tuple(contact_links)
        self.preshapes = dict(preshapes)
        self.grip = dict(grip)
        self.raw_sidecar = raw_sidecar or {}
        self._mesh_cache: dict[str, Any] = {}

    def __repr__(self) -> str:
        return f"HandModel({self.name!r}, n_q={self.n_q}, n_a={self.n_a}, urdf={str(self.urdf_path)!r})"

    # joints --------------------------------------------------------------
    @property
    def movable_joints(self) -> tuple[Joint, ...]:
        return tuple(j for j in self.urdf.joints if j.type in MOVABLE)

    @property
    def joint_names(self) -> list[str]:
        """Movable joints, in URDF order (the columns of ``q``)."""
        return [j.name for j in self.movable_joints]

    @property
    def joint_types(self) -> list[str]:
        return [j.type for j in self.movable_joints]

    @property
    def n_q(self) -> int:
        return len(self.movable_joints)

    @property
    def limits(self) -> np.ndarray:
        """(n_q, 2) float: lower, upper of each movable joint (rad or m)."""
        return np.array([[j.lower, j.upper] for j in self.movable_joints], dtype=float).reshape(-1, 2)

    @property
    def efforts(self) -> np.ndarray:
        return np.array([j.effort for j in self.movable_joints], dtype=float)

    @property
    def velocities(self) -> np.ndarray:
        return np.array([j.velocity for j in self.movable_joints], dtype=float)

    def joint_index(self, name: str) -> int:
        return self.joint_names.index(name)

    def joint(self, name: str) -> Joint:
        return next(j for j in self.urdf.joints if j.name == name)

    # DOFs ----------------------------------------------------------------
    @property
    def dof_names(self) -> list[str]:
        return [d.name for d in self.dofs]

    @property
    def dof_roles(self) -> list[str]:
        return [d.role for d in self.dofs]

    @property
    def n_a(self) -> int:
        return len(self.dofs)

    def dof(self, name: str) -> Dof:
        return self.dofs[self.dof_names.index(name)]

    def dof_index(self, name: str) -> int:
        return self.dof_names.index(name)

    def dof_type(self, name: str) -> str:
        """``revolute`` or ``prismatic``: the type of the DOF's first joint (continuous counts as revolute)."""
        jt = self.joint(next(iter(self.dof(name).joints))).type
        return "prismatic" if jt == "prismatic" else "revolute"

    @property
    def C(self) -> np.ndarray:
        """(n_q, n_a) float coupling matrix: q = C a + b."""
        C = np.zeros((self.n_q, self.n_a))
        idx = {n: i for i, n in enumerate(self.joint_names)}
        for k, d in enumerate(self.dofs):
            for jn, (r, _) in d.joints.items():
                C[idx[jn], k] = r
        return C

    @property
    def b(self) -> np.ndarray:
        """(n_q,) float coupling offsets."""
        b = np.zeros(self.n_q)
        idx = {n: i for i, n in enumerate(self.joint_names)}
        for d in self.dofs:
            for jn, (_, o) in d.joints.items():
                b[idx[jn]] = o
        return b

    def q_from_a(self, a: np.ndarray) -> np.ndarray:
        """Joint values from DOF values: ``a`` (g, n_a) or (n_a,) -> (g, n_q) or (n_q,)."""
        a = np.asarray(a, dtype=float)
        return a @ self.C.T + self.b

    @property
    def dof_limits(self) -> np.ndarray:
        """(n_a, 2) float: the range of each DOF keeping every joint it drives inside its limits."""
        out = np.empty((self.n_a, 2))
        lim = {j.name: (j.lower, j.upper) for j in self.movable_joints}
        for k, d in enumerate(self.dofs):
            lo, hi = -np.inf, np.inf
            for jn, (r, o) in d.joints.items():
                ends = sorted(((lim[jn][0] - o) / r, (lim[jn][1] - o) / r))
                lo, hi = max(lo, ends[0]), min(hi, ends[1])
            out[k] = lo, hi
        return out

    def open_dofs(self, aperture: float = 0.0) -> np.ndarray:
        """(n_a,) float: each close DOF at its ``open`` value (moved ``aperture`` of the way
        toward its closing limit), preshape DOFs at their lower limit."""
        lim = self.dof_limits
        a = lim[:, 0].copy()
        for k, d in enumerate(self.dofs):
            if d.role == "close":
                a[k] = d.open if d.open is not None else lim[k, 0 if d.close_direction > 0 else 1]
                end = lim[k, 1] if d.close_direction > 0 else lim[k, 0]
                a[k] += aperture * (end - a[k])
        return a

    def family_open_dofs(self, family: str) -> np.ndarray:
        """(n_a,) float: :meth:`open_dofs` with the family's own opening (sidecar
        ``families.<family>.open_deg``) where it gives one."""
        a = self.open_dofs()
        fam = self.families.get(family)
        for dn, v in (fam.open if fam else {}).items():
            a[self.dof_index(dn)] = v
        return a

    @property
    def palm_side_links(self) -> tuple[str, ...]:
        """The links whose contact is the palm's: the sidecar's ``families.power.palm_links`` (links
        rigid with the palm while closing, e.g. the SDH's finger bases, whose faces are the knuckle
        plane), else the palm link alone. A power grasp needs one of them in contact."""
        fam = self.families.get("power")
        return tuple(fam.palm_links) if fam is not None and fam.palm_links else (self.palm_link,)

    # links ---------------------------------------------------------------
    @property
    def link_names(self) -> list[str]:
        return list(self.urdf.links)

    @property
    def link_masses(self) -> dict[str, float]:
        return {n: l.mass for n, l in self.urdf.links.items()}

    @property
    def total_mass(self) -> float:
        return float(sum(self.link_masses.values()))

    def link_meshes(self, link: str):
        """The link's collision geometry merged into one mesh in the link frame
        (:func:`graspqm.urdf.collision_mesh`), loaded once and cached.

        Returns
        -------
        trimesh.Trimesh
            A copy: changing it does not change the cache.
        """
        if link not in self.urdf.links:
            raise KeyError(f"{self.name}: no link {link!r}")
        if link not in self._mesh_cache:
            self._mesh_cache[link] = collision_mesh(self.urdf.links[link])
        return self._mesh_cache[link].copy()


# --------------------------------------------------------------------------- loading


def _num(value, path, key, what="a number") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(path, f"expected {what}, got {value!r}", key)
    return float(value)


def _names(value, path, key) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise InputError(path, f"expected a list of names, got {value!r}", key)
    return value


def _unit_value(d: dict, stem: str, path, key, unit: str) -> float | None:
    """Read ``{stem}_deg`` / ``{stem}_mm`` of a config mapping in internal units."""
    found = [s for s in _UNITS if f"{stem}_{s}" in d]
    if not found:
        return None
    s = found[0]
    if s != unit:
        raise InputError(path, f"this DOF is in {unit}; write {stem}_{unit}", f"{key}.{stem}_{s}")
    return _num(d[f"{stem}_{s}"], path, f"{key}.{stem}_{s}") * _UNITS[s]


def load_hand(sidecar_path: str | os.PathLike) -> HandModel:
    """Load and check a hand from its sidecar YAML (which names the URDF).

    Parameters
    ----------
    sidecar_path : path of ``hand.yaml``

    Returns
    -------
    HandModel

    Raises
    ------
    InputError
        Naming the file (sidecar or URDF) and the key at fault; see :func:`check_hand`.
    """
    sp = Path(sidecar_path)
    raw = read_yaml(sp)
    if not isinstance(raw, dict):
        raise InputError(sp, "expected a mapping at the top level")
    for k in ("urdf", "palm_link", "dofs", "closing"):
        if k not in raw:
            raise InputError(sp, "required key missing", k)
    if not isinstance(raw["urdf"], str):
        raise InputError(sp, f"expected a file name, got {raw['urdf']!r}", "urdf")
    urdf = parse_urdf((sp.parent / raw["urdf"]).resolve())
    jtypes = {j.name: j.type for j in urdf.joints}

    # closing
    cl = raw["closing"]
    if not isinstance(cl, dict):
        raise InputError(sp, "expected a mapping", "closing")
    step_rad = _num(cl.get("step_deg", 1.0), sp, "closing.step_deg") * _UNITS["deg"]
    step_m = _num(cl.get("step_mm", 0.5), sp, "closing.step_mm") * _UNITS["mm"]
    closing = Closing(str(cl.get("strategy")), step_rad, step_m,
                      {k: v for k, v in cl.items() if k not in ("strategy", "step_deg", "step_mm")})

    # dofs
    if not isinstance(raw["dofs"], dict) or not raw["dofs"]:
        raise InputError(sp, "expected a non-empty mapping of DOF names", "dofs")
    dofs = []
    for dn, d in raw["dofs"].items():
        key = f"dofs.{dn}"
        if not isinstance(d, dict) or not isinstance(d.get("joints"), dict) or not d["joints"]:
            raise InputError(sp, "expected {role: ..., joints: {joint: [ratio, offset]}}", key)
        joints = {}
        for jn, ro in d["joints"].items():
            jkey = f"{key}.joints.{jn}"
            if not isinstance(ro, (list, tuple)) or len(ro) != 2:
                raise InputError(sp, f"expected [ratio, offset], got {ro!r}", jkey)
            joints[str(jn)] = (_num(ro[0], sp, jkey), _num(ro[1], sp, jkey))
        first = jtypes.get(next(iter(joints)))
        unit = "mm" if first == "prismatic" else "deg"
        cd = d.get("close_direction", 1)
        if cd not in (1, -1):
            raise InputError(sp, f"expected 1 or -1, got {cd!r}", f"{key}.close_direction")
        extra = {k: v for k, v in d.items() if k not in ("role", "joints", "close_direction", "max_effort",
                                                          "strain_threshold", "open_deg", "open_mm")}
        dofs.append(Dof(str(dn), str(d.get("role")), joints, _unit_value(d, "open", sp, key, unit), int(cd),
                        None if d.get("max_effort") is None else _num(d["max_effort"], sp, f"{key}.max_effort"),
                        None if d.get("strain_threshold") is None
                        else _num(d["strain_threshold"], sp, f"{key}.strain_threshold"), extra))
    # URDF <mimic> joints the sidecar does not list follow their leader's DOF.
    listed = {jn for d in dofs for jn in d.joints}
    for j in urdf.joints:
        if j.type in MOVABLE and j.name not in listed and j.mimic:
            leader, mult, off = j.mimic
            for d in dofs:
                if leader in d.joints:
                    r, o = d.joints[leader]
                    d.joints[j.name] = (mult * r, mult * o + off)

    # fingers
    fingers = {}
    fr = raw.get("fingers") or {}
    if not isinstance(fr, dict):
        raise InputError(sp, "expected a mapping of finger names", "fingers")
    for fn, f in fr.items():
        key = f"fingers.{fn}"
        if not isinstance(f, dict):
            raise InputError(sp, "expected {dof: ..., joints: [...], links: [...]}", key)
        fd = f.get("dofs", f.get("dof"))
        fd = [fd] if isinstance(fd, str) else fd
        fingers[str(fn)] = Finger(str(fn), tuple(_names(fd, sp, f"{key}.dofs")),
                                  tuple(_names(f.get("joints", []), sp, f"{key}.joints")),
                                  tuple(_names(f.get("links", []), sp, f"{key}.links")))

    # preshapes: {dof}_deg / {dof}_mm -> grid in internal units
    preshapes = {}
    pr = raw.get("preshapes") or {}
    if not isinstance(pr, dict):
        raise InputError(sp, "expected a mapping", "preshapes")
    names = {d.name: d for d in dofs}
    apertures = np.zeros(1)
    for k, vals in pr.items():
        key = f"preshapes.{k}"
        if k == "aperture":  # fractions of each close DOF's travel already closed at the pre-grasp
            if not isinstance(vals, list) or not vals:
                raise InputError(sp, f"expected a non-empty list of fractions in [0, 1), got {vals!r}", key)
            apertures = np.array([_num(v, sp, key) for v in vals])
            if ((apertures < 0) | (apertures >= 1)).any():
                raise InputError(sp, f"fractions must be in [0, 1), got {vals!r}", key)
            continue
        stem, _, unit = str(k).rpartition("_")
        if unit not in _UNITS or stem not in names:
            raise InputError(sp, f"expected <preshape DOF>_deg or _mm, DOFs are {list(names)}", key)
        if not isinstance(vals, list) or not vals:
            raise InputError(sp, f"expected a non-empty list, got {vals!r}", key)
        dof_unit = "mm" if jtypes.get(next(iter(names[stem].joints))) == "prismatic" else "deg"
        if unit != dof_unit:
            raise InputError(sp, f"DOF {stem} is in {dof_unit}", key)
        preshapes[stem] = np.array([_num(v, sp, key) for v in vals]) * _UNITS[unit]

    families = _parse_families(raw.get("families"), sp, names, jtypes)

    axis = raw.get("approach_axis", [0, 0, 1])
    if not isinstance(axis, list) or len(axis) != 3:
        raise InputError(sp, f"expected [x, y, z], got {axis!r}", "approach_axis")
    axis = np.array([_num(v, sp, "approach_axis") for v in axis])
    if np.linalg.norm(axis) == 0:
        raise InputError(sp, "approach axis is zero", "approach_axis")
    grip = raw.get("grip") or {}
    if not isinstance(grip, dict):
        raise InputError(sp, "expected a mapping", "grip")
    model = HandModel(
        name=str(raw.get("name", sp.parent.name)), sidecar_path=sp.resolve(), urdf=urdf,
        palm_link=str(raw["palm_link"]), approach_axis=axis / np.linalg.norm(axis), closing=closing,
        dofs=dofs, fingers=fingers,
        contact_links=_names(raw.get("contact_links", [raw["palm_link"]]), sp, "contact_links"),
        preshapes=preshapes, grip=grip, raw_sidecar=raw, apertures=apertures, families=families,
    )
    check_hand(model)
    return model


def _parse_families(raw, sp: Path, dofs: dict, jtypes: dict) -> dict | None:
    """The sidecar's ``families``: ``{family: {share: s, open_deg: {close DOF: deg}}}`` (``open_mm`` for a
    prismatic DOF); None when absent (precision only)."""
    if raw is None:
        return None
    if not isinstance(raw, dict) or not raw:
        raise InputError(sp, f"expected a mapping of family -> {{share: ...}}, families are {list(FAMILIES)}",
                         "families")
    out = {}
    for name, spec in raw.items():
        key = f"families.{name}"
        if name not in FAMILIES:
            raise InputError(sp, f"unknown grasp family; expected one of {list(FAMILIES)}", key)
        spec = {"share": spec} if isinstance(spec, (int, float)) and not isinstance(spec, bool) else spec
        if not isinstance(spec, dict):
            raise InputError(sp, "expected {share: number, open_deg: {...}}", key)
        unknown = set(spec) - {"share", "open_deg", "open_mm", "palm_links"}
        if unknown:
            raise InputError(sp, f"unknown keys {sorted(unknown)}; expected share, open_deg, open_mm, palm_links",
                             key)
        share = _num(spec.get("share", 1.0), sp, f"{key}.share")
        if share < 0:
            raise InputError(sp, f"share must be >= 0, got {share}", f"{key}.share")
        opened = {}
        for unit in ("deg", "mm"):
            for dn, v in (spec.get(f"open_{unit}") or {}).items():
                k = f"{key}.open_{unit}.{dn}"
                want = ("mm" if dn in dofs and jtypes.get(next(iter(dofs[dn].joints))) == "prismatic" else "deg")
                if dn in dofs and unit != want:
                    raise InputError(sp, f"DOF {dn} is in {want}", k)  # an unknown DOF: check_families says so
                opened[str(dn)] = _num(v, sp, k) * _UNITS[unit]
        if opened and name != "power":
            raise InputError(sp, "only the power family opens the hand its own way", key)
        palm = spec.get("palm_links") or []
        if palm and name != "power":
            raise InputError(sp, "only the power family has palm links", f"{key}.palm_links")
        if not isinstance(palm, list) or not all(isinstance(x, str) for x in palm):
            raise InputError(sp, f"expected a list of link names, got {palm!r}", f"{key}.palm_links")
        out[str(name)] = GraspFamily(str(name), share, opened, tuple(palm))
    if sum(f.share for f in out.values()) <= 0:
        raise InputError(sp, "the shares add up to 0: no attempt would be drawn", "families")
    return out


# --------------------------------------------------------------------------- checks


def _check_palm_links(model: "HandModel", source, key: str) -> None:
    """The power family's palm links: contact links (a power grasp is one they touch) that do not move
    while the fingers close (the palm and what is rigid with it)."""
    moving = {ln for f in model.fingers.values() for ln in f.links}
    given = bool(model.families.get("power") and model.families["power"].palm_links)
    pkey = "families.power.palm_links" if given else key
    psrc = model.sidecar_path if given else source
    for ln in model.palm_side_links:
        if ln not in model.contact_links:
            raise InputError(psrc, f"a power grasp needs the palm in contact, but {ln!r} is not in the "
                             f"contact_links of {model.sidecar_path.name}", pkey)
        if ln in moving:
            raise InputError(model.sidecar_path, f"{ln!r} is a finger link that moves while closing; palm links are "
                             "the palm and links rigid with it", "families.power.palm_links")


def check_families(model: "HandModel", shares, source, key: str) -> None:
    """Refuse a grasp family the hand cannot do, naming ``source`` and ``key`` (the sidecar's
    ``families`` or the config's ``candidates.families``): ``power`` needs the palm among the contact
    links (its grasp is defined by the palm's contact), ``antipodal`` two fingers to oppose."""
    for name, share in shares.items():
        share = share.share if isinstance(share, GraspFamily) else share
        if name not in FAMILIES:
            raise InputError(source, f"unknown grasp family; expected one of {list(FAMILIES)}", f"{key}.{name}")
        if not share:
            continue
        fam = model.families.get(name)
        if name == "power":
            _check_palm_links(model, source, f"{key}.{name}")
        lim = model.dof_limits
        close = [d.name for d in model.dofs if d.role == "close"]
        for dn, v in (fam.open if fam else {}).items():
            if dn not in close:
                raise InputError(model.sidecar_path, f"not a close DOF; close DOFs are {close}",
                                 f"families.{name}.open_deg.{dn}")
            k = model.dof_index(dn)
            if not lim[k, 0] - _TOL <= v <= lim[k, 1] + _TOL:
                raise InputError(model.sidecar_path, f"{v:g} is outside the DOF's range [{lim[k, 0]:g}, "
                                 f"{lim[k, 1]:g}] (rad or m)", f"families.{name}.open_deg.{dn}")
        if name == "antipodal" and len(model.fingers) < 2:
            raise InputError(source, f"an antipodal grasp needs two opposed fingers; {model.sidecar_path.name} "
                             f"has {len(model.fingers)}", f"{key}.{name}")


def check_hand(model: HandModel) -> None:
    """Check a hand's URDF and sidecar against each other.

    Raises
    ------
    InputError
        Naming the file and key: a movable joint without limits (or lower >= upper),
        a coupling naming a joint not in the URDF (or a fixed one), a coupling ratio
        of 0, a joint driven by two DOFs or by none, an unknown DOF role, an unknown
        closing strategy or a non-positive step, a sidecar link not in the URDF, a
        palm moved by a joint, a finger whose links are not a chain (or whose joints
        are not on it, or whose DOFs are not close DOFs), a preshape outside its DOF's range, a
        palm link that is not the URDF's root link.
    """
    sp, up, urdf = model.sidecar_path, model.urdf_path, model.urdf
    joints = {j.name: j for j in urdf.joints}
    for j in model.movable_joints:
        if not (math.isfinite(j.lower) and math.isfinite(j.upper)):
            raise InputError(up, "movable joint needs <limit lower=... upper=...>", f"joint {j.name} limit")
        if j.lower >= j.upper:
            raise InputError(up, f"lower limit {j.lower} is not below upper {j.upper}", f"joint {j.name} limit")
    if model.palm_link not in urdf.links:
        raise InputError(sp, f"link {model.palm_link!r} is not in {up.name}", "palm_link")
    if model.palm_link != urdf.root:
        # one rule for the check, the planner and the simulation, which holds the hand by its root link
        raise InputError(sp, f"palm link {model.palm_link!r} must be the root link of {up.name} (its root is "
                         f"{urdf.root!r}): put the palm frame in the root link, or make the palm link the root "
                         "(docs/hands.md, Your own hand)", "palm_link")
    if model.closing.strategy not in STRATEGIES:
        raise InputError(sp, f"unknown closing strategy {model.closing.strategy!r}; expected one of {STRATEGIES}",
                         "closing.strategy")
    if model.closing.step_rad <= 0 or model.closing.step_m <= 0:
        raise InputError(sp, "closing step must be positive", "closing.step_deg")
    driver: dict[str, str] = {}
    seen = set()
    for d in model.dofs:
        key = f"dofs.{d.name}"
        if d.name in seen:
            raise InputError(sp, "DOF listed twice", key)
        seen.add(d.name)
        if d.role not in ROLES:
            raise InputError(sp, f"unknown role {d.role!r}; expected one of {ROLES}", f"{key}.role")
        for jn, (r, o) in d.joints.items():
            jkey = f"{key}.joints.{jn}"
            if jn not in joints:
                raise InputError(sp, f"joint {jn!r} is not in {up.name}", jkey)
            if joints[jn].type not in MOVABLE:
                raise InputError(sp, f"joint {jn!r} is {joints[jn].type}; only movable joints can be driven", jkey)
            if r == 0:
                raise InputError(sp, "coupling ratio is 0: the joint would never move", jkey)
            if jn in driver:
                raise InputError(sp, f"joint {jn!r} is driven by two DOFs ({driver[jn]} and {d.name})", jkey)
            driver[jn] = d.name
    for jn in model.joint_names:
        if jn not in driver:
            raise InputError(sp, f"movable joint {jn!r} of {up.name} is driven by no DOF; add it to one", "dofs")
    lim = model.dof_limits
    for k, d in enumerate(model.dofs):
        if not lim[k, 0] <= lim[k, 1]:
            raise InputError(sp, "no DOF value keeps all its joints inside their limits", f"dofs.{d.name}.joints")
        if d.open is not None and not (lim[k, 0] - _TOL <= d.open <= lim[k, 1] + _TOL):
            raise InputError(sp, f"open value outside the DOF's range {lim[k].tolist()}", f"dofs.{d.name}")
    for i, ln in enumerate(model.contact_links):
        if ln not in urdf.links:
            raise InputError(sp, f"link {ln!r} is not in {up.name}", f"contact_links[{i}]")
    for fn, f in model.fingers.items():
        key = f"fingers.{fn}"
        if not f.links:
            raise InputError(sp, "a finger needs at least one link", f"{key}.links")
        for dn in f.dofs:
            if dn not in seen:
                raise InputError(sp, f"DOF {dn!r} is not in dofs", f"{key}.dofs")
            if model.dof(dn).role != "close":
                raise InputError(sp, f"DOF {dn!r} has role {model.dof(dn).role}; a finger's DOFs close",
                                 f"{key}.dofs")
        for ln in f.links:
            if ln not in urdf.links:
                raise InputError(sp, f"link {ln!r} is not in {up.name}", f"{key}.links")
        for a, b_ in zip(f.links, f.links[1:]):
            if a not in {j.parent for j in ancestors(urdf, b_)}:
                raise InputError(sp, f"links are not a chain: {b_!r} does not hang from {a!r}", f"{key}.links")
        path_joints = {j.name for j in ancestors(urdf, f.links[-1])}
        for jn in f.joints:
            if jn not in joints:
                raise InputError(sp, f"joint {jn!r} is not in {up.name}", f"{key}.joints")
            if jn not in path_joints:
                raise InputError(sp, f"joint {jn!r} does not move the finger's links", f"{key}.joints")
            if driver.get(jn) not in f.dofs:
                raise InputError(sp, f"joint {jn!r} is driven by {driver.get(jn)!r}, not by the finger's DOFs",
                                 f"{key}.joints")
    for dn, grid in model.preshapes.items():
        k = model.dof_index(dn)
        if model.dofs[k].role != "preshape":
            raise InputError(sp, f"DOF {dn!r} is not a preshape DOF", "preshapes")
        if grid.min() < lim[k, 0] - _TOL or grid.max() > lim[k, 1] + _TOL:
            raise InputError(sp, f"values outside the DOF's range {np.degrees(lim[k]).round(3).tolist()} deg/m",
                             f"preshapes.{dn}")
    check_families(model, model.families, sp, "families")
    make_rule(model)  # the closing strategy's own requirements on the fingers' joints


def joint_caps(hand) -> tuple[np.ndarray, np.ndarray]:
    """Each joint's force/torque cap (N*m or N) before the grip scale, and which joints close.

    One source of truth: a close DOF's ``max_effort`` in the sidecar is the cap of the
    joints it drives one to one (coupling ratio +-1); a coupled joint at another ratio
    keeps its URDF ``effort``. A URDF ``effort`` that differs from the sidecar's is
    overruled, with a warning naming both files. Joints with neither get 1.
    """
    efforts = np.asarray(hand.efforts, dtype=float).copy()
    close = np.zeros(len(efforts), dtype=bool)
    for d in hand.dofs:
        for jn, (ratio, _) in d.joints.items():
            i = hand.joint_names.index(jn)
            urdf = efforts[i]
            has_urdf = bool(np.isfinite(urdf) and urdf > 0)
            if d.role == "close":
                close[i] = True
                if d.max_effort is not None and abs(abs(ratio) - 1.0) < 1e-9:
                    if has_urdf and not math.isclose(urdf, d.max_effort, rel_tol=1e-6):
                        logging.getLogger("graspqm.hands").warning(
                            "%s: joint %s: the sidecar's dofs.%s.max_effort %.4g overrules the effort %.4g of %s",
                            hand.sidecar_path, jn, d.name, d.max_effort, urdf, hand.urdf_path)
                    efforts[i] = float(d.max_effort)
                    continue
                if not has_urdf:
                    efforts[i] = float(d.max_effort or 1.0)
            elif not has_urdf:
                efforts[i] = 1.0
    return efforts, close
