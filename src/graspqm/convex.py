"""Convex decomposition of an object's mesh for the physics engine, and its cache.

pybullet moves only convex shapes (docs/simulation.md), so the objects stage
(:func:`graspqm.stages.objects.run_prepare_object`) decomposes each mesh with coacd into
convex parts, within a Hausdorff bound of the mesh (:func:`convex_hausdorff`),
caching each decomposition by the mesh and the parameters (:func:`convex_cache_key`).
The parts are written as one OBJ file, one ``o`` block per part
(:func:`convex_parts_text`, read back by :func:`read_convex_parts`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import trimesh

from .errors import InputError
from .io import read_json, write_json, write_text

LOG = logging.getLogger("graspqm.convex")

#: Bumped when the cached decomposition format or the way parts are made changes.
CONVEX_CACHE_VERSION = 2

#: Decomposition defaults. ``hull_ratio``: an object whose volume is at least this
#: fraction of its convex hull's, and whose hull is within ``max_hausdorff_mm`` of it,
#: is treated as convex and not decomposed. ``max_hausdorff_mm``: the bound on the
#: Hausdorff distance between the mesh and its parts (:func:`convex_hausdorff`); while
#: a decomposition is above it, coacd runs again with ``threshold`` times
#: ``refine_factor``, at most ``max_tries`` runs in all, and the closest is kept.
#: ``max_part_vertices``: each of coacd's parts simplified to at most this many vertices
#: (:func:`simplify_hull`; 0 = as coacd made it; a convex object's own hull is kept
#: whole). The other keys are coacd's (``max_convex_hull``: at most that many parts,
#: -1 = no bound; ``decimate`` + ``max_ch_vertex``: coacd's own vertex cap, which shrinks
#: parts more for the same cap).
DEFAULT_CONVEX: dict[str, Any] = {
    "hull_ratio": 0.99,
    "max_hausdorff_mm": 2.0,
    "max_tries": 2,
    "refine_factor": 0.5,
    "max_part_vertices": 256,
    "threshold": 0.03,
    "max_convex_hull": 128,
    "preprocess_mode": "auto",
    "preprocess_resolution": 30,
    "resolution": 500,
    "mcts_nodes": 15,
    "mcts_iterations": 40,
    "mcts_max_depth": 2,
    "merge": True,
    "decimate": False,
    "max_ch_vertex": 128,
    "seed": 0,
}

#: Keys of :data:`DEFAULT_CONVEX` that are graspqm's, not coacd's.
_OWN_CONVEX_KEYS = ("hull_ratio", "max_hausdorff_mm", "max_tries", "refine_factor", "max_part_vertices")



@dataclass
class ConvexResult:
    """A convex decomposition: parts in the object frame and how it was obtained.

    ``hausdorff``: :func:`convex_hausdorff` of the parts against the mesh (m);
    ``tries``: one record per coacd run (``threshold``, ``n_parts``, ``hausdorff_mm``,
    ``seconds``), empty for the hull; ``threshold``: the coacd threshold of the parts
    kept (None for the hull).
    """

    parts: list[trimesh.Trimesh]
    method: str
    params: dict[str, Any]
    cache_key: str | None
    from_cache: bool
    seconds: float
    hausdorff: dict[str, float] = field(default_factory=dict)
    tries: list[dict[str, Any]] = field(default_factory=list)
    threshold: float | None = None

    @property
    def volume(self) -> float:
        return float(sum(p.volume for p in self.parts))

    @property
    def n_vertices(self) -> int:
        """Vertices over all parts."""
        return int(sum(len(p.vertices) for p in self.parts))

    @property
    def max_vertices_per_part(self) -> int:
        return int(max(len(p.vertices) for p in self.parts))


def convex_params(overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Decomposition parameters: :data:`DEFAULT_CONVEX` updated by ``overrides``."""
    params = dict(DEFAULT_CONVEX)
    for k, v in (overrides or {}).items():
        if k not in DEFAULT_CONVEX:
            raise InputError(None, f"unknown convex decomposition parameter; known: {sorted(DEFAULT_CONVEX)}", key=f"convex.{k}")
        params[k] = v
    return params


def convex_cache_key(mesh: trimesh.Trimesh, params: Mapping[str, Any]) -> str:
    """Hash of the mesh geometry, the decomposition parameters and the coacd version."""
    import coacd

    h = hashlib.sha256()
    h.update(f"graspqm-convex-v{CONVEX_CACHE_VERSION};coacd-{_coacd_version(coacd)};".encode())
    h.update(json.dumps(dict(params), sort_keys=True).encode())
    h.update(np.ascontiguousarray(mesh.vertices, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype="<i8").tobytes())
    return h.hexdigest()[:32]


def _coacd_version(coacd) -> str:
    try:
        from importlib.metadata import version

        return version("coacd")
    except Exception:
        return getattr(coacd, "__version__", "unknown")


def _run_coacd(mesh: trimesh.Trimesh, params: Mapping[str, Any]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Call coacd, on one OpenMP thread (reproducible); its parts as (vertices, faces)."""
    import coacd
    from threadpoolctl import threadpool_limits

    coacd.set_log_level("error")
    args = {k: v for k, v in params.items() if k not in _OWN_CONVEX_KEYS}
    with threadpool_limits(limits=1, user_api="openmp"):
        parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)), **args)
    return [(np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)) for v, f in parts]


def simplify_hull(vertices: np.ndarray, max_vertices: int) -> np.ndarray:
    """At most ``max_vertices`` of a convex part's vertices whose hull stays closest to it.

    Greedy farthest-point insertion (Quickhull stopped early): start from the extreme
    points of a tetrahedron, then add the vertex farthest outside the current hull until
    ``max_vertices`` are kept or every vertex is inside. The simplified hull lies inside
    the part; it is within the largest remaining outside distance of it.

    Parameters
    ----------
    vertices : (n, 3) float
    max_vertices : int
        At least 4.

    Returns
    -------
    kept : (k, 3) float
        ``k <= max_vertices`` of ``vertices``.
    """
    from scipy.spatial import ConvexHull, QhullError

    v = np.asarray(vertices, dtype=float)
    if len(v) <= max_vertices:
        return v
    centre = v.mean(axis=0)
    first = int(np.argmax(np.linalg.norm(v - centre, axis=1)))
    second = int(np.argmax(np.linalg.norm(v - v[first], axis=1)))
    line = v[second] - v[first]
    off = np.cross(v - v[first], line)
    third = int(np.argmax(np.linalg.norm(off, axis=1)))
    normal = np.cross(line, v[third] - v[first])
    fourth = int(np.argmax(np.abs((v - v[first]) @ normal)))
    kept = list(dict.fromkeys([first, second, third, fourth]))
    if len(kept) < 4:
        return v
    while len(kept) < max_vertices:
        try:
            planes = ConvexHull(v[kept]).equations
        except QhullError:  # nearly flat so far (a thin part): joggle, only to pick the next point
            planes = ConvexHull(v[kept], qhull_options="QJ").equations
        outside = (v @ planes[:, :3].T + planes[:, 3]).max(axis=1)
        outside[kept] = -np.inf
        far = int(np.argmax(outside))
        if outside[far] <= 1e-9:
            break
        kept.append(far)
    return v[kept]


def _coacd_parts(mesh: trimesh.Trimesh, params: Mapping[str, Any]) -> list[trimesh.Trimesh]:
    """coacd's parts, each re-hulled (every part pybullet gets is exactly convex and wound
    outward) and simplified to ``max_part_vertices`` when that is set."""
    cap = int(params.get("max_part_vertices", 0))
    parts = []
    for v, _ in _run_coacd(mesh, params):
        if len(v) < 4:
            continue
        if cap >= 4:
            v = simplify_hull(v, cap)
        parts.append(trimesh.convex.convex_hull(v))
    return [p for p in parts if p.volume > 0]


def convex_decomposition(
    mesh: trimesh.Trimesh,
    params: Mapping[str, Any] | None = None,
    cache_dir: str | os.PathLike | None = None,
) -> ConvexResult:
    """Convex parts of a mesh for pybullet, within a Hausdorff bound of it where coacd can.

    The mesh's hull (never simplified) when the mesh is nearly convex (``hull_ratio``)
    and the hull is within ``max_hausdorff_mm``; else coacd, run again with a finer ``threshold``
    (times ``refine_factor``) while its parts are farther than ``max_hausdorff_mm``
    from the mesh, at most ``max_tries`` runs; the closest parts are kept (the caller
    warns when they are still above the bound).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Metres, object frame.
    params : dict, optional
        Overrides of :data:`DEFAULT_CONVEX`.
    cache_dir : path-like, optional
        Folder of cached decompositions (``<key>.obj`` and ``<key>.json``, the record
        of the runs), keyed by :func:`convex_cache_key`; a hit skips coacd.
    """
    params = convex_params(params)
    bound = float(params["max_hausdorff_mm"]) / 1000.0
    t0 = time.perf_counter()
    key = convex_cache_key(mesh, params)
    cached = Path(cache_dir) / f"{key}.obj" if cache_dir is not None else None
    if cached is not None and cached.is_file() and cached.with_suffix(".json").is_file():
        try:
            parts = read_convex_parts(cached)
            record = read_json(cached.with_suffix(".json"))
            return ConvexResult(
                parts, record["method"], params, key, True, time.perf_counter() - t0,
                record["hausdorff"], record["tries"], record["threshold"],
            )
        except (InputError, KeyError, TypeError, ValueError):
            LOG.warning("%s: unreadable cached decomposition; recomputing", cached)

    def done(parts, method, h, tries, threshold) -> ConvexResult:
        if cached is not None:
            write_text(convex_parts_text(parts), cached)
            write_json({"method": method, "hausdorff": h, "tries": tries, "threshold": threshold},
                       cached.with_suffix(".json"))
        return ConvexResult(parts, method, params, key, False, time.perf_counter() - t0, h, tries, threshold)

    hull = mesh.convex_hull
    if mesh.is_watertight and mesh.volume >= params["hull_ratio"] * hull.volume:
        # not simplified: a simplified hull need not keep the facet the object rests on
        # (the tiny study's lemon rolled off its pose before every grasp)
        h = convex_hausdorff(mesh, [hull])
        if h["hausdorff"] <= bound:
            return done([hull], "hull", h, [], None)
    tries: list[dict[str, Any]] = []
    best: tuple[list[trimesh.Trimesh], dict[str, float], float] | None = None
    threshold = float(params["threshold"])
    for _ in range(max(1, int(params["max_tries"]))):
        t1 = time.perf_counter()
        parts = _coacd_parts(mesh, {**params, "threshold": threshold})
        if not parts:
            LOG.warning("coacd returned no usable parts at threshold %.4g", threshold)
            threshold *= float(params["refine_factor"])
            continue
        h = convex_hausdorff(mesh, parts)
        tries.append({
            "threshold": threshold, "n_parts": len(parts), "n_vertices": int(sum(len(p.vertices) for p in parts)),
            "hausdorff_mm": h["hausdorff"] * 1000.0, "seconds": time.perf_counter() - t1,
        })
        if best is None or h["hausdorff"] < best[1]["hausdorff"]:
            best = (parts, h, threshold)
        if h["hausdorff"] <= bound:
            break
        threshold *= float(params["refine_factor"])
    if best is None:
        LOG.warning("coacd returned no usable parts; using the convex hull")
        best = ([hull], convex_hausdorff(mesh, [hull]), None)
    parts, h, threshold = best
    return done(parts, "coacd", h, tries, threshold)


#: Each part is grown by this much (Minkowski sum with an octahedron) before the union:
#: coacd's parts touch along its cut planes, or leave slits of tens of micrometres
#: between them, and a boolean keeps the two faces as an inner wall; grown, they
#: overlap and merge. So slits narrower than twice this count as closed (no finger
#: enters them) and the union's surface moves by at most sqrt(3) times this, m.
UNION_GROWTH = 5e-5

_OCTAHEDRON = np.vstack([np.eye(3), -np.eye(3)])


def parts_union(parts: list[trimesh.Trimesh], growth: float = UNION_GROWTH) -> trimesh.Trimesh:
    """The union of convex parts as one closed mesh (manifold boolean), its surface
    what the physics collides with.

    Parts are grown by ``growth`` first (each the hull of its vertices offset along
    +-x, +-y, +-z, so no point moves more than ``growth``), so that parts touching along a
    cut plane merge instead of leaving an inner wall. Falls back to the parts
    concatenated (inner walls kept) when the boolean fails, with a warning.
    """
    if len(parts) == 1:
        return parts[0]
    grown = [
        trimesh.convex.convex_hull((np.asarray(p.vertices)[:, None, :] + growth * _OCTAHEDRON).reshape(-1, 3))
        for p in parts
    ]
    try:
        union = trimesh.boolean.union(grown, engine="manifold")
        if len(union.faces):
            return union
    except Exception as e:  # manifold raises on degenerate input
        LOG.warning("union of %d convex parts failed (%s); measuring against the parts' surfaces", len(parts), e)
    return trimesh.util.concatenate(list(parts))


def _surface_points(mesh: trimesh.Trimesh, spacing: float, seed: int, max_points: int) -> np.ndarray:
    """Vertices plus area-uniform samples, about one per ``spacing**2`` of surface."""
    n = int(np.clip(mesh.area / spacing**2, 1000, max_points))
    samples, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return np.vstack([np.asarray(mesh.vertices, dtype=float), samples])


def _max_distance(
    points: np.ndarray, surface: trimesh.Trimesh, k: int = 8, keep: Any = None, chunk: int = 512
) -> float:
    """Largest distance from ``points`` to ``surface``, exact (up to float rounding).

    The surface is split into triangles of edges at most 3 mm (the same surface);
    each point's distance to its ``k`` triangles of nearest centroid is an upper bound
    ``u``, and every other triangle is at least ``d_k - r`` away (``d_k`` the k-th
    centroid distance, ``r`` the largest centroid-to-vertex distance), a lower bound.
    Only points whose bounds leave them a chance of being the largest get an exact
    query (trimesh.proximity.closest_point on the original surface), so the result is
    the exact maximum at a fraction of the cost of querying every point. ``keep``
    (points -> bool mask), when given, drops points from the maximum; it is asked only
    about the points that could be the largest, most distant first.
    """
    from scipy.spatial import cKDTree

    if len(points) == 0:
        return 0.0
    v, f = trimesh.remesh.subdivide_to_size(surface.vertices, surface.faces, 0.003)
    tri = trimesh.Trimesh(v, f, process=False).triangles
    centres = tri.mean(axis=1)
    r = float(np.linalg.norm(tri - centres[:, None, :], axis=2).max())
    k = min(k, len(tri))
    dc, idx = cKDTree(centres).query(points, k)
    dc, idx = dc.reshape(len(points), k), idx.reshape(len(points), k)
    rep = np.repeat(points, k, axis=0)
    near = trimesh.triangles.closest_point(tri[idx.ravel()], rep)
    upper = np.linalg.norm(near - rep, axis=1).reshape(len(points), k).min(axis=1)
    if keep is None:
        lower = np.minimum(upper, np.maximum(dc[:, -1] - r, 0.0))
        best = float(lower.max())
        open_ = np.flatnonzero(upper > best)
        if len(open_):
            best = max(best, float(trimesh.proximity.closest_point(surface, points[open_])[1].max()))
        return best
    best = 0.0
    order = np.argsort(-upper, kind="stable")
    for start in range(0, len(order), chunk):
        ids = order[start : start + chunk]
        ids = ids[upper[ids] > best]
        if len(ids) == 0:
            break
        ids = ids[np.asarray(keep(points[ids]), dtype=bool)]
        if len(ids):
            best = max(best, float(trimesh.proximity.closest_point(surface, points[ids])[1].max()))
    return best


def convex_hausdorff(
    mesh: trimesh.Trimesh,
    parts: list[trimesh.Trimesh],
    spacing: float = 0.002,
    seed: int = 0,
    max_points: int = 20000,
) -> dict[str, float]:
    """Two-sided Hausdorff distance between a mesh's surface and its convex parts' union.

    The distance that matters for grasping is how far the surface the physics collides
    with (the boundary of the union of the parts) lies from the surface the grasp was
    planned on (the mesh), in either direction: a part bulging out of the mesh touches
    a finger early; a stretch of mesh surface buried inside a part (a bowl's cavity
    filled in) lets a planned contact sink into the physics shape. Each surface is
    sampled (its vertices plus area-uniform points, about one per ``spacing**2``,
    seeded, at most ``max_points``) and every sample's distance is taken to the
    *other surface*: a mesh point inside a part is measured to the union's surface,
    not 0. The distances from the samples are exact; sampling can only miss a larger
    distance between samples (by less than the distance between neighbouring samples).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The planned surface, metres.
    parts : list of trimesh.Trimesh
        Convex parts, metres, same frame.
    spacing : float
        Sample spacing on each surface, m.
    seed : int
        Seed of the surface samples.
    max_points : int
        Cap on samples per surface (plus its vertices).

    Returns
    -------
    distances : dict of str to float
        ``hausdorff`` (the larger of the two directions), ``mesh_to_parts`` (largest
        distance from the mesh surface to the union's surface) and ``parts_to_mesh``
        (from the union's surface to the mesh), m.
    """
    union = parts_union(parts)
    a = _surface_points(mesh, spacing, seed, max_points)
    b = _surface_points(union, spacing, seed + 1, max_points)
    m2p = _max_distance(a, union)
    outside = (lambda x: ~mesh.contains(x)) if mesh.is_watertight else None
    p2m = _max_distance(b, mesh, keep=outside)
    return {"hausdorff": max(m2p, p2m), "mesh_to_parts": m2p, "parts_to_mesh": p2m}


def convex_parts_text(parts: list[trimesh.Trimesh]) -> str:
    """OBJ text with one ``o part_NNN`` block per part (pybullet loads it as a compound)."""
    lines = ["# convex parts for pybullet: one o block per part, metres, object frame"]
    offset = 1
    for i, part in enumerate(parts):
        lines.append(f"o part_{i:03d}")
        lines.extend(f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in part.vertices)
        lines.extend(f"f {a + offset} {b + offset} {c + offset}" for a, b, c in part.faces)
        offset += len(part.vertices)
    return "\n".join(lines) + "\n"


def read_convex_parts(path: str | os.PathLike) -> list[trimesh.Trimesh]:
    """Read a file written by :func:`convex_parts_text` back into its parts.

    Returns
    -------
    parts : list of trimesh.Trimesh
    """
    blocks: list[tuple[list, list]] = []
    vertices: list[list[float]] = []
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise InputError(path, f"cannot read convex parts ({e})") from None
    for line in text.splitlines():
        tok = line.split()
        if not tok:
            continue
        if tok[0] == "o":
            blocks.append(([], []))
        elif tok[0] == "v" and blocks:
            blocks[-1][0].append(len(vertices))
            vertices.append([float(t) for t in tok[1:4]])
        elif tok[0] == "f" and blocks:
            blocks[-1][1].append([int(t.split("/")[0]) - 1 for t in tok[1:4]])
    if not blocks:
        raise InputError(path, "no 'o' blocks: not a convex parts file")
    allv = np.asarray(vertices, dtype=float)
    parts = []
    for vids, faces in blocks:
        first = vids[0] if vids else 0
        parts.append(trimesh.Trimesh(allv[vids], np.asarray(faces, dtype=np.int64) - first, process=False))
    return parts
