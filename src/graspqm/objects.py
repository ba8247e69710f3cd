"""Objects stage: load a mesh, check it, and compute what the later stages need.

For one object this module computes, in the object frame (the mesh origin, metres):
volume, centre of mass ``com``, the characteristic length ``rho`` (largest distance
from ``com`` to a vertex, docs/metrics.md), mass and inertia per weight variant, the
stable resting poses on a table with their probabilities, and a convex decomposition
for the physics engine (pybullet moves only convex shapes, docs/simulation.md).

The stage writes three files per object, read back by :func:`load_object`::

    results/objects/{object}/mesh.obj          normalised mesh (metres, repaired)
    results/objects/{object}/convex_parts.obj  one ``o`` block per convex part
    results/objects/{object}/properties.json   :class:`ObjectProperties`
"""

from __future__ import annotations

import json
import logging
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from .convex import read_convex_parts
from .errors import InputError
from .io import REMAKE_HINT, read_json
from .stable_poses import StablePose, stable_poses

LOG = logging.getLogger("graspqm.objects")

MESH_FILE = "mesh.obj"
CONVEX_FILE = "convex_parts.obj"
PROPERTIES_FILE = "properties.json"


# Relative size below which a mesh counts as flat (no thickness in some direction).
_FLAT_RTOL = 1e-6


# ----------------------------------------------------------------------------------
# loading


def load_mesh(path: str | os.PathLike, scale: float = 1.0, allow_any_size: bool = False) -> trimesh.Trimesh:
    """Load a mesh file (OBJ, STL, PLY, anything trimesh reads), scaled to metres.

    A file holding a scene is concatenated into one mesh. A mesh that is not
    watertight is repaired (merge vertices, fill holes, fix normals); when it is still
    open its mass properties must come from its convex hull. Every repair and every
    oddity is logged as a WARNING naming the file, and listed by code in
    ``mesh.metadata["graspqm"]["warnings"]`` (see :data:`MESH_WARNINGS`). The other
    flags there: ``watertight``, ``repaired``, ``mass_from_hull``, ``n_bodies``.

    Parameters
    ----------
    path : path-like
        Mesh file.
    scale : float
        Factor from the file's units to metres (0.001 for millimetres).
    allow_any_size : bool
        Accept a largest extent outside :data:`SIZE_LIMITS` (after scaling).

    Returns
    -------
    mesh : trimesh.Trimesh
        Vertices merged, in metres, in the file's own frame.

    Raises
    ------
    InputError
        Missing, empty or unreadable file; no faces; NaN or infinite vertices; a flat
        mesh (all vertices in one plane); a scale that is not a positive number; a
        largest extent outside the hard size limits (unless ``allow_any_size``).
    """
    path = Path(path)
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise InputError(path, f"scale must be a positive number, got {scale!r}", key="scale")
    if not path.is_file():
        raise InputError(path, "mesh file not found")
    if path.stat().st_size == 0:
        raise InputError(path, "mesh file is empty")
    try:
        # process=False: keep NaN vertices visible so they are reported, not dropped
        raw = trimesh.load_scene(path, process=False).to_mesh()
    except Exception as e:  # trimesh raises many kinds for bad files
        raise InputError(path, f"unreadable mesh ({type(e).__name__}: {e})") from None
    vertices = np.asarray(raw.vertices, dtype=float)
    faces = np.asarray(raw.faces, dtype=np.int64)
    if len(faces) == 0 or len(vertices) == 0:
        raise InputError(path, "mesh has no faces (empty, or not a mesh format trimesh can read)")
    if not np.all(np.isfinite(vertices)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(vertices), axis=1)))
        raise InputError(path, f"mesh has {bad} vertices with NaN or infinite coordinates")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise InputError(path, "mesh faces index vertices that do not exist")

    mesh = trimesh.Trimesh(vertices=vertices * float(scale), faces=faces, process=True)
    _check_not_flat(mesh, path)
    warnings: dict[str, str] = {}
    _check_size(mesh, path, float(scale), allow_any_size, warnings)

    repaired = False
    if not mesh.is_watertight:
        n_faces = len(mesh.faces)
        mesh.merge_vertices()
        trimesh.repair.fill_holes(mesh)
        if len(mesh.faces) > n_faces:
            warnings["holes_filled"] = (f"mesh is open; {len(mesh.faces) - n_faces} faces added to fill its holes "
                                        "(check the mesh: its mass properties depend on the filling)")
        volume_before = mesh.volume if mesh.is_watertight else None
        trimesh.repair.fix_normals(mesh)
        if volume_before is not None and volume_before < 0:
            warnings["inverted_faces"] = "mesh was inside out (its faces wound inwards); faces inverted"
        repaired = True
    elif not mesh.is_winding_consistent or mesh.volume < 0:
        inside_out = bool(mesh.is_winding_consistent and mesh.volume < 0)
        trimesh.repair.fix_normals(mesh)
        warnings["inverted_faces"] = (
            "mesh was inside out (its faces wound inwards); faces inverted" if inside_out
            else "faces were inconsistently wound; winding repaired")
        repaired = True
    watertight = bool(mesh.is_watertight)
    if not watertight:
        warnings["hull_fallback"] = ("mesh is not watertight even after repair; mass properties and stable "
                                     "poses use its convex hull")
    n_bodies = int(mesh.body_count)
    if n_bodies > 1:
        warnings["disjoint_parts"] = (f"mesh has {n_bodies} disjoint parts; they are treated as one rigid object "
                                      "(give one object per file if they are separate things)")
    for message in warnings.values():
        LOG.warning("%s: %s", path, message)
    mesh.metadata["graspqm"] = {
        "source": str(path),
        "scale": float(scale),
        "watertight": watertight,
        "repaired": repaired,
        "mass_from_hull": not watertight,
        "n_bodies": n_bodies,
        "warnings": sorted(warnings),
    }
    return mesh


#: Largest extent of an object after scaling, metres: outside ``warn`` a warning,
#: outside ``error`` an error unless the object says ``allow_any_size: true``.
SIZE_LIMITS = {"warn": (0.005, 1.0), "error": (0.001, 5.0)}

#: Codes of the warnings :func:`load_mesh` can give (``mesh.metadata["graspqm"]["warnings"]``).
MESH_WARNINGS = ("unusual_size", "holes_filled", "inverted_faces", "hull_fallback", "disjoint_parts")

# File units a mesh is commonly written in, as scale factors to metres.
_UNITS_TO_M = {"millimetres": 0.001, "centimetres": 0.01, "inches": 0.0254}


def _suggest_scale(extent: float, scale: float) -> str:
    """A hint naming the ``scale`` that brings ``extent`` (m) into the plausible range."""
    lo, hi = SIZE_LIMITS["warn"]
    raw = extent / scale
    for unit, factor in _UNITS_TO_M.items():
        if lo <= raw * factor <= hi and not math.isclose(factor, scale):
            return f"if the file is in {unit}, set `scale: {factor}` (largest extent {raw * factor * 1000:.4g} mm)"
    return "set the object's `scale` (file units -> metres)"


def _check_size(mesh: trimesh.Trimesh, path: Path, scale: float, allow_any_size: bool,
                warnings: dict[str, str]) -> None:
    """Warn or raise when the object's largest extent (m) is implausible for a graspable object."""
    extent = float(np.max(mesh.extents))
    (wlo, whi), (elo, ehi) = SIZE_LIMITS["warn"], SIZE_LIMITS["error"]
    if wlo <= extent <= whi:
        return
    what = (f"largest extent is {extent:.4g} m after scale {scale:g}, outside the plausible "
            f"{wlo * 1000:g} mm - {whi:g} m of a graspable object")
    hint = _suggest_scale(extent, scale)
    if not (elo <= extent <= ehi) and not allow_any_size:
        raise InputError(path, f"{what}; {hint}, or set `allow_any_size: true` for the object to accept it",
                         key="scale")
    warnings["unusual_size"] = f"{what}; {hint}"


def _check_not_flat(mesh: trimesh.Trimesh, path: Path) -> None:
    """Raise when every vertex lies in one plane (or on one line or point)."""
    centred = mesh.vertices - mesh.vertices.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    if sv[0] <= 0 or sv[-1] <= _FLAT_RTOL * sv[0]:
        raise InputError(
            path,
            "mesh is flat: all vertices lie in one plane, so it has no volume "
            f"(extents {np.round(mesh.extents, 9).tolist()} in metres)",
        )


# ----------------------------------------------------------------------------------
# the properties


@dataclass
class Variant:
    """One weight variant of an object (the paper prints objects light and heavy).

    Attributes
    ----------
    name : str
    mass : float
        kg.
    density : float
        kg/m^3 (uniform).
    friction : float
        Lateral friction coefficient of the object's surface.
    inertia : (3, 3) float
        Inertia tensor about the centre of mass, object-frame axes, kg m^2.
    principal_inertia : (3,) float
        Eigenvalues of ``inertia`` (pybullet's ``localInertiaDiagonal``), ascending.
    principal_axes : (3, 3) float
        Rotation whose columns are the principal axes in the object frame
        (``inertia = R diag(principal_inertia) R^T``, det R = +1).
    principal_quat : (4,) float
        ``principal_axes`` as a quaternion (x, y, z, w): the inertial frame
        orientation to give pybullet.
    """

    name: str
    mass: float
    density: float
    friction: float
    inertia: np.ndarray
    principal_inertia: np.ndarray
    principal_axes: np.ndarray
    principal_quat: np.ndarray


@dataclass
class ObjectProperties:
    """Everything later stages need to know about an object (object frame, SI units).

    Attributes
    ----------
    name : str
    source : str
        Mesh file the properties were computed from.
    scale : float
        File units -> metres.
    n_vertices, n_faces : int
        Of the normalised mesh.
    bounds : (2, 3) float
        Axis-aligned bounds, m.
    extents : (3,) float
        m.
    volume : float
        m^3 (of the convex hull when ``mass_from_hull``).
    hull_volume : float
        m^3.
    com : (3,) float
        Centre of mass (uniform density), m.
    rho : float
        Largest distance from ``com`` to a vertex of the mesh, m.
    watertight, repaired, mass_from_hull : bool
        Mesh checks (see :func:`load_mesh`).
    variants : dict of str to Variant
    stable_poses : list of StablePose
        The kept poses, most probable first.
    stable_pose_floor : float
        Poses whose raw probability is below this were dropped (the top one is always kept).
    stable_pose_coverage : float
        Sum of the raw probabilities of the kept poses.
    convex : dict
        ``method`` ("hull" or "coacd"), ``n_parts``, ``n_vertices`` (over all parts),
        ``max_vertices_per_part``, ``hausdorff_mm`` (:func:`convex_hausdorff`, with its
        two directions ``mesh_to_parts_mm`` and ``parts_to_mesh_mm``), ``volume`` (sum
        over parts), ``threshold`` (coacd's, of the parts kept), ``tries`` (one record
        per coacd run), ``params``, ``cache_key``.
    warnings : list of str
        Codes of the warnings the mesh raised (:data:`MESH_WARNINGS`), also in the log.
    """

    name: str
    source: str
    scale: float
    n_vertices: int
    n_faces: int
    bounds: np.ndarray
    extents: np.ndarray
    volume: float
    hull_volume: float
    com: np.ndarray
    rho: float
    watertight: bool
    repaired: bool
    mass_from_hull: bool
    variants: dict[str, Variant]
    stable_poses: list[StablePose]
    stable_pose_floor: float
    stable_pose_coverage: float
    convex: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict (arrays as nested lists)."""
        d = {k: _plain(v) for k, v in self.__dict__.items() if k not in ("variants", "stable_poses")}
        d["variants"] = {k: {a: _plain(b) for a, b in v.__dict__.items()} for k, v in self.variants.items()}
        d["stable_poses"] = [{a: _plain(b) for a, b in p.__dict__.items()} for p in self.stable_poses]
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "ObjectProperties":
        d = dict(d)
        for k in ("bounds", "extents", "com"):
            d[k] = np.asarray(d[k], dtype=float)
        d["variants"] = {
            k: Variant(**{a: (np.asarray(b, dtype=float) if isinstance(b, list) else b) for a, b in v.items()})
            for k, v in d["variants"].items()
        }
        d["stable_poses"] = [
            StablePose(**{**p, "transform": np.asarray(p["transform"], dtype=float)}) for p in d["stable_poses"]
        ]
        return cls(**d)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n"

    @classmethod
    def from_json(cls, text: str) -> "ObjectProperties":
        return cls.from_dict(json.loads(text))


def _plain(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def mass_properties(mesh: trimesh.Trimesh, use_hull: bool = False) -> tuple[float, np.ndarray, np.ndarray]:
    """Volume, centre of mass and unit-density inertia of a solid mesh.

    Returns
    -------
    volume : float
        m^3.
    com : (3,) float
    inertia : (3, 3) float
        About ``com``, object axes, for density 1 (scale by the density in kg/m^3).
    """
    solid = mesh.convex_hull if use_hull else mesh
    # trimesh's moment_inertia is about the centre of mass, scaled by mesh.density
    inertia = np.asarray(solid.moment_inertia, dtype=float) / float(solid.density)
    return float(solid.volume), np.asarray(solid.center_mass, dtype=float), inertia


def make_variant(
    name: str, spec: Mapping[str, Any], volume: float, inertia_unit: np.ndarray, friction: float
) -> Variant:
    """One weight variant from ``{"mass": kg}`` or ``{"density": kg/m^3}`` (+ optional ``friction``)."""
    key = f"variants.{name}"
    if not isinstance(spec, Mapping):
        raise InputError(None, f"expected a mapping with 'mass' or 'density', got {spec!r}", key=key)
    unknown = set(spec) - {"mass", "density", "friction"}
    if unknown:
        raise InputError(None, f"unknown keys {sorted(unknown)}; expected 'mass' or 'density' (+ 'friction')", key=key)
    if ("mass" in spec) == ("density" in spec):
        raise InputError(None, "give exactly one of 'mass' (kg) or 'density' (kg/m^3)", key=key)
    value = spec.get("mass", spec.get("density"))
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise InputError(None, f"mass/density must be a positive number, got {value!r}", key=key)
    if "mass" in spec:
        mass, density = float(value), float(value) / volume
    else:
        density, mass = float(value), float(value) * volume
    mu = float(spec.get("friction", friction))
    if not (math.isfinite(mu) and mu >= 0):
        raise InputError(None, f"friction must be a non-negative number, got {mu!r}", key=key)
    inertia = density * inertia_unit
    inertia = 0.5 * (inertia + inertia.T)
    diag, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:  # keep a proper rotation for the inertial frame
        axes[:, 2] *= -1.0
    return Variant(
        name=name,
        mass=mass,
        density=density,
        friction=mu,
        inertia=inertia,
        principal_inertia=diag,
        principal_axes=axes,
        principal_quat=Rotation.from_matrix(axes).as_quat(),
    )


# ----------------------------------------------------------------------------------
# preparing an object


def obj_text(mesh: trimesh.Trimesh) -> str:
    """OBJ text of a mesh: vertices and faces only, 8 decimals (10 nm in metres)."""
    return trimesh.exchange.obj.export_obj(
        mesh, include_normals=False, include_color=False, include_texture=False, digits=8
    )


def prepare_object(
    mesh_path: str | os.PathLike,
    *,
    name: str | None = None,
    scale: float = 1.0,
    variants: Mapping[str, Mapping[str, float]] | None = None,
    friction: float = 0.5,
    stable_pose_floor: float = 0.05,
    max_stable_poses: int = 6,
    stable_pose_merge_deg: float = 15.0,
    keep_upright_pose: bool = True,
    mesh: trimesh.Trimesh | None = None,
    allow_any_size: bool = False,
) -> tuple[trimesh.Trimesh, ObjectProperties]:
    """Load and measure an object (no convex decomposition, nothing written).

    Parameters
    ----------
    mesh_path : path-like
        Mesh file (any units; see ``scale``).
    name : str, optional
        Object name; default the file's stem.
    scale : float
        File units -> metres.
    variants : dict of str to dict
        Weight variants, ``{"light": {"mass": 0.2}, "heavy": {"density": 1200}}``;
        an entry may override ``friction``. Default one variant ``"default"`` of
        density 1000 kg/m^3.
    friction : float
        Object surface friction coefficient.
    stable_pose_floor : float
        Drop stable poses less probable than this (raw probability).
    max_stable_poses : int
        Keep at most this many stable poses.
    stable_pose_merge_deg : float
        Merge resting facets whose normals are this close, degrees (0 disables).
    keep_upright_pose : bool
        Keep the modelled pose (base down) whenever it is stable, even below the floor.
    mesh : trimesh.Trimesh, optional
        The already loaded mesh (from :func:`load_mesh`), to skip reading the file.
    allow_any_size : bool
        Accept an object of any size (see :func:`load_mesh`).

    Returns
    -------
    mesh : trimesh.Trimesh
        The normalised mesh (metres).
    properties : ObjectProperties
        With an empty ``convex`` entry.
    """
    if mesh is None:
        mesh = load_mesh(mesh_path, scale, allow_any_size)
    flags = mesh.metadata.get("graspqm", {})
    from_hull = bool(flags.get("mass_from_hull", not mesh.is_watertight))
    if not (0.0 <= stable_pose_floor < 1.0):
        raise InputError(mesh_path, f"must be in [0, 1), got {stable_pose_floor!r}", key="stable_pose_floor")
    if int(max_stable_poses) < 1:
        raise InputError(mesh_path, f"must be at least 1, got {max_stable_poses!r}", key="max_stable_poses")
    if not variants:
        variants = {"default": {"density": 1000.0}}

    volume, com, inertia_unit = mass_properties(mesh, use_hull=from_hull)
    if volume <= 0:
        raise InputError(mesh_path, f"mesh encloses no volume ({volume:.3g} m^3): inside out or open")
    try:
        made = {k: make_variant(k, v, volume, inertia_unit, friction) for k, v in variants.items()}
    except InputError as e:
        raise InputError(mesh_path, e.problem, key=e.key) from None
    poses, coverage = stable_poses(
        mesh, com, stable_pose_floor, int(max_stable_poses), stable_pose_merge_deg, keep_upright_pose
    )
    rho = float(np.max(np.linalg.norm(mesh.vertices - com, axis=1)))
    props = ObjectProperties(
        name=name or Path(mesh_path).stem,
        source=str(mesh_path),
        scale=float(flags.get("scale", scale)),
        n_vertices=len(mesh.vertices),
        n_faces=len(mesh.faces),
        bounds=np.asarray(mesh.bounds, dtype=float),
        extents=np.asarray(mesh.extents, dtype=float),
        volume=volume,
        hull_volume=float(mesh.convex_hull.volume),
        com=com,
        rho=rho,
        watertight=bool(flags.get("watertight", mesh.is_watertight)),
        repaired=bool(flags.get("repaired", False)),
        mass_from_hull=from_hull,
        variants=made,
        stable_poses=poses,
        stable_pose_floor=float(stable_pose_floor),
        stable_pose_coverage=coverage,
        warnings=list(flags.get("warnings", [])),
    )
    return mesh, props


# ----------------------------------------------------------------------------------
# reading what the stage wrote


@dataclass
class ObjectModel:
    """A prepared object as downstream stages use it.

    Attributes
    ----------
    mesh : trimesh.Trimesh
        Normalised mesh, metres, object frame.
    properties : ObjectProperties
    convex_path : pathlib.Path
        ``convex_parts.obj``, to give pybullet's ``createCollisionShape(fileName=...)``.
    """

    mesh: trimesh.Trimesh
    properties: ObjectProperties
    convex_path: Path
    _parts: list[trimesh.Trimesh] | None = field(default=None, repr=False)

    @property
    def name(self) -> str:
        return self.properties.name

    @property
    def convex_parts(self) -> list[trimesh.Trimesh]:
        """The convex parts as meshes (read on first use), e.g. for fcl collision checks."""
        if self._parts is None:
            self._parts = read_convex_parts(self.convex_path)
        return self._parts


@dataclass(frozen=True)
class ObjectFiles:
    """The three files of a prepared object, named one by one.

    A workflow stage passes these (its declared rule inputs) instead of the stage
    folder, so that it reads only the files it was given.
    """

    properties: Path
    mesh: Path
    convex: Path

    def __post_init__(self):
        for name in ("properties", "mesh", "convex"):
            object.__setattr__(self, name, Path(getattr(self, name)))

    @classmethod
    def in_folder(cls, directory: str | os.PathLike) -> "ObjectFiles":
        """The files under their usual names in a stage folder ``results/objects/{object}/``."""
        d = Path(directory)
        return cls(properties=d / PROPERTIES_FILE, mesh=d / MESH_FILE, convex=d / CONVEX_FILE)

    @property
    def folder_name(self) -> str:
        """Name of the folder holding ``properties.json``: the object's name in the workflow's layout."""
        return self.properties.parent.name


def load_object(source: str | os.PathLike | ObjectFiles) -> ObjectModel:
    """Read ``mesh.obj``, ``convex_parts.obj`` and ``properties.json``.

    ``source`` is either a stage folder (the files under their usual names in it) or an
    :class:`ObjectFiles` naming each file.
    """
    files = source if isinstance(source, ObjectFiles) else ObjectFiles.in_folder(source)
    props_path, mesh_path, convex_path = files.properties, files.mesh, files.convex
    try:
        props = ObjectProperties.from_dict(read_json(props_path))
    except (TypeError, KeyError, AttributeError) as e:
        raise InputError(props_path, f"not an object properties file ({e}); {REMAKE_HINT}") from None
    if not mesh_path.is_file():
        raise InputError(mesh_path, "mesh file not found")
    if not convex_path.is_file():
        raise InputError(convex_path, "convex parts file not found")
    # process=False keeps the vertex order the properties were computed on
    try:
        mesh = trimesh.load_mesh(mesh_path, process=False)
    except Exception as e:  # trimesh raises many kinds for bad files
        raise InputError(mesh_path, f"unreadable mesh ({type(e).__name__}: {e}); {REMAKE_HINT}") from None
    if (len(mesh.vertices), len(mesh.faces)) != (props.n_vertices, props.n_faces):
        raise InputError(mesh_path, f"mesh has {len(mesh.vertices)} vertices and {len(mesh.faces)} faces, "
                         f"{props_path.name} says {props.n_vertices} and {props.n_faces}: truncated or from "
                         f"another run; {REMAKE_HINT}")
    return ObjectModel(mesh=mesh, properties=props, convex_path=convex_path)
