"""URDF reading: links (visual and collision geometry, inertials), joints and the tree.

:func:`parse_urdf` reads a URDF into an :class:`Urdf` (the subset graspqm uses:
primitive and mesh geometry, ``package://`` mesh paths resolved next to the URDF,
``<mimic>`` joints); :func:`ancestors` walks the tree. The hand model built on it,
with the sidecar's actuation, is :mod:`graspqm.hands`.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .errors import InputError

#: Joint types that move (URDF ``type``); the others (``fixed``) do not.
MOVABLE = ("revolute", "prismatic", "continuous")


@dataclass(frozen=True)
class Geometry:
    """One collision element: ``kind`` in box | cylinder | sphere | mesh, in the link frame."""

    kind: str
    origin: np.ndarray  # (4, 4) element frame in the link frame
    size: tuple[float, ...] = ()  # box (x, y, z); cylinder (radius, length); sphere (radius,)
    filename: Path | None = None  # mesh, resolved
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Link:
    name: str
    mass: float
    collisions: tuple[Geometry, ...]
    inertia: np.ndarray | None = None  # (3, 3) kg m^2 about the link's centre of mass, when the URDF gives it


@dataclass(frozen=True)
class Joint:
    """A URDF joint. Limits in rad or m (NaN when missing); ``origin`` (4, 4) in the parent link frame."""

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray  # (3,) unit, in the joint frame
    lower: float
    upper: float
    effort: float
    velocity: float
    mimic: tuple[str, float, float] | None = None  # (leader joint, multiplier, offset)


@dataclass(frozen=True)
class Urdf:
    path: Path
    name: str
    links: dict[str, Link]
    joints: tuple[Joint, ...]
    root: str


def _floats(text: str | None, n: int, default: tuple[float, ...], path: Path, key: str) -> tuple[float, ...]:
    if text is None:
        if default is None:
            raise InputError(path, f"expected {n} numbers, attribute missing", key)
        return default
    try:
        vals = tuple(float(v) for v in text.split())
    except ValueError:
        raise InputError(path, f"expected {n} numbers, got {text!r}", key) from None
    if len(vals) != n:
        raise InputError(path, f"expected {n} numbers, got {text!r}", key)
    return vals


def _origin(elem: ET.Element | None, path: Path, key: str) -> np.ndarray:
    T = np.eye(4)
    if elem is None:
        return T
    xyz = _floats(elem.get("xyz"), 3, (0.0, 0.0, 0.0), path, key + " origin xyz")
    rpy = _floats(elem.get("rpy"), 3, (0.0, 0.0, 0.0), path, key + " origin rpy")
    # URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z.
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    T[:3, 3] = xyz
    return T


def _inertia(elem: ET.Element | None, path: Path, key: str) -> np.ndarray | None:
    """The (3, 3) tensor of an ``<inertia ixx=... />`` element (missing entries 0), or None without one."""
    if elem is None:
        return None
    try:
        v = {a: float(elem.get(a, 0.0)) for a in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    except ValueError:
        raise InputError(path, "inertia entries must be numbers", f"{key} inertia") from None
    return np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])


def _resolve_mesh(filename: str, urdf_path: Path, key: str) -> Path:
    """Mesh file of a URDF: relative to the URDF's folder; ``package://`` and ``file://`` stripped."""
    base = urdf_path.parent
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    candidates = []
    if filename.startswith("package://"):
        rel = Path(filename[len("package://"):])
        # package://pkg/meshes/x.stl: try the folder of the URDF, then without the
        # package name, then the URDF's parent folders (the usual ROS layout).
        candidates = [base / rel, base / Path(*rel.parts[1:])] if len(rel.parts) > 1 else [base / rel]
        candidates += [p / rel for p in base.parents] + [p / Path(*rel.parts[1:]) for p in base.parents
                                                         if len(rel.parts) > 1]
    else:
        p = Path(filename)
        candidates = [p if p.is_absolute() else base / p]
    for c in candidates:
        if c.is_file():
            return c
    raise InputError(urdf_path, f"mesh file {filename!r} not found (looked for {candidates[0]})", key)


def parse_urdf(path: str | os.PathLike) -> Urdf:
    """Parse a URDF into links (mass, collision geometry) and joints.

    Raises
    ------
    InputError
        On a file that is not URDF, an unknown joint type, a joint naming a missing
        link, a link with two parents, more than one root, or a missing mesh file.
    """
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except FileNotFoundError:
        raise InputError(path, "URDF file not found") from None
    except ET.ParseError as e:
        raise InputError(path, f"not valid XML: {e}") from None
    if root.tag != "robot":
        raise InputError(path, f"root element is <{root.tag}>, expected <robot>")
    links: dict[str, Link] = {}
    for le in root.findall("link"):
        name = le.get("name")
        if not name:
            raise InputError(path, "a <link> has no name", "link")
        key = f"link {name}"
        mass_e = le.find("inertial/mass")
        mass = float(mass_e.get("value", 0.0)) if mass_e is not None else 0.0
        inertia = _inertia(le.find("inertial/inertia"), path, key)
        geoms = []
        for k, ce in enumerate(le.findall("collision")):
            gkey = f"{key} collision {k}"
            T = _origin(ce.find("origin"), path, gkey)
            ge = ce.find("geometry")
            shape = ge[0] if ge is not None and len(ge) else None
            if shape is None:
                raise InputError(path, "collision without geometry", gkey)
            if shape.tag == "box":
                geoms.append(Geometry("box", T, _floats(shape.get("size"), 3, None, path, gkey + " box size")))
            elif shape.tag == "cylinder":
                geoms.append(Geometry("cylinder", T, (float(shape.get("radius")), float(shape.get("length")))))
            elif shape.tag == "sphere":
                geoms.append(Geometry("sphere", T, (float(shape.get("radius")),)))
            elif shape.tag == "mesh":
                fn = shape.get("filename")
                if not fn:
                    raise InputError(path, "mesh without filename", gkey)
                scale = _floats(shape.get("scale"), 3, (1.0, 1.0, 1.0), path, gkey + " mesh scale")
                geoms.append(Geometry("mesh", T, (), _resolve_mesh(fn, path, gkey), scale))
            else:
                raise InputError(path, f"unsupported collision geometry <{shape.tag}>", gkey)
        if name in links:
            raise InputError(path, "link defined twice", key)
        links[name] = Link(name, mass, tuple(geoms), inertia)
    joints = []
    parent_of: dict[str, str] = {}
    for je in root.findall("joint"):
        name, jtype = je.get("name"), je.get("type")
        key = f"joint {name}"
        if jtype not in MOVABLE + ("fixed",):
            raise InputError(path, f"joint type {jtype!r} not supported (revolute, prismatic, continuous, fixed)",
                             key)
        pe, ce = je.find("parent"), je.find("child")
        parent = pe.get("link") if pe is not None else None
        child = ce.get("link") if ce is not None else None
        for role, ln in (("parent", parent), ("child", child)):
            if ln not in links:
                raise InputError(path, f"{role} link {ln!r} is not a <link> of the URDF", key)
        if child in parent_of:
            raise InputError(path, f"link {child!r} has two parent joints", key)
        parent_of[child] = name
        axis = np.array(_floats(je.find("axis").get("xyz") if je.find("axis") is not None else None,
                                3, (1.0, 0.0, 0.0), path, key + " axis"))
        if jtype != "fixed":
            if np.linalg.norm(axis) == 0:
                raise InputError(path, "axis is zero", key + " axis")
            axis = axis / np.linalg.norm(axis)
        lim = je.find("limit")
        nan = float("nan")
        lower = upper = effort = velocity = nan
        if lim is not None:
            lower, upper = (float(lim.get(a)) if lim.get(a) is not None else nan for a in ("lower", "upper"))
            effort, velocity = (float(lim.get(a)) if lim.get(a) is not None else nan for a in ("effort", "velocity"))
        if jtype == "continuous":  # unbounded: one turn either way, so posture metrics stay finite
            lower, upper = -math.pi, math.pi
        if jtype == "fixed":
            lower = upper = 0.0
        mim = je.find("mimic")
        mimic = None
        if mim is not None:
            mimic = (mim.get("joint"), float(mim.get("multiplier", 1.0)), float(mim.get("offset", 0.0)))
        joints.append(Joint(name, jtype, parent, child, _origin(je.find("origin"), path, key), axis,
                            lower, upper, effort, velocity, mimic))
    roots = [ln for ln in links if ln not in parent_of]
    if len(roots) != 1:
        raise InputError(path, f"expected one root link, found {len(roots)}: {roots[:5]}", "link")
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        raise InputError(path, "two joints share a name", "joint")
    return Urdf(path, root.get("name", path.stem), links, tuple(joints), roots[0])


def collision_mesh(link: Link):
    """A link's collision elements merged into one ``trimesh.Trimesh`` in the link frame.

    Primitives become meshes (cylinders with 32 sides, spheres icospheres); a link without
    collision geometry gives an empty mesh. A mesh file that will not load raises
    :class:`InputError` naming it.
    """
    import trimesh  # only the planner and the renders need meshes, not a URDF's reader

    parts = []
    for g in link.collisions:
        if g.kind == "box":
            m = trimesh.creation.box(extents=g.size)
        elif g.kind == "cylinder":
            m = trimesh.creation.cylinder(radius=g.size[0], height=g.size[1], sections=32)
        elif g.kind == "sphere":
            m = trimesh.creation.icosphere(subdivisions=2, radius=g.size[0])
        else:
            try:
                m = trimesh.load(g.filename, force="mesh")
            except Exception as e:  # trimesh raises many types on a bad file
                raise InputError(g.filename, f"cannot load mesh of link {link.name}: {e}") from None
            m = m.copy()
            m.apply_scale(np.asarray(g.scale, dtype=float))
        m.apply_transform(g.origin)
        parts.append(m)
    if not parts:
        return trimesh.Trimesh()
    return trimesh.util.concatenate(parts) if len(parts) > 1 else parts[0]


def ancestors(urdf: Urdf, link: str) -> list[Joint]:
    """Joints from the root down to ``link`` (root first)."""
    by_child = {j.child: j for j in urdf.joints}
    chain = []
    while link in by_child:
        j = by_child[link]
        chain.append(j)
        link = j.parent
    return chain[::-1]
