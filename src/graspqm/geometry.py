"""The collision geometry, built once: fcl shapes of meshes and the hand's links as reusable fcl objects.

A convex piece (every URDF primitive, and each convex component of a user's mesh) becomes an
``fcl.Convex``, a non-convex piece a BVH mesh; :class:`LinkGeometry` holds a link's pieces,
hull vertices and enclosing polytope. The queries on them are :mod:`graspqm.collision`.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np
import trimesh
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

#: Relative tolerance of the convexity test of a mesh component (hull volume vs volume).
_CONVEX_RTOL = 1e-3


#: Convex pieces with more hull vertices than this stay BVH meshes: fcl's GJK on large
#: ``fcl.Convex`` shapes misjudged distances in our tests (see ObjectCollider).
_MAX_CONVEX_VERTICES = 64


def bvh(vertices: np.ndarray, faces: np.ndarray) -> fcl.BVHModel:
    """An fcl BVH triangle mesh of ``vertices`` (n, 3) and ``faces`` (m, 3)."""
    m = fcl.BVHModel()
    m.beginModel(len(vertices), len(faces))
    m.addSubModel(np.asarray(vertices, dtype=float), np.asarray(faces, dtype=np.int32))
    m.endModel()
    return m


def convex_shape(mesh: trimesh.Trimesh) -> fcl.Convex:
    """The mesh's convex hull as an ``fcl.Convex`` (GJK distance queries)."""
    hull = mesh.convex_hull
    faces = np.column_stack((np.full(len(hull.faces), 3), hull.faces)).ravel()
    return fcl.Convex(np.asarray(hull.vertices, dtype=float), len(hull.faces), faces)


def _is_convex(mesh: trimesh.Trimesh) -> bool:
    if len(mesh.faces) < 4:
        return False
    try:
        hv = mesh.convex_hull.volume
    except Exception:  # qhull fails on flat pieces
        return False
    if len(mesh.convex_hull.vertices) > _MAX_CONVEX_VERTICES:
        return False
    v = abs(mesh.volume) if mesh.is_watertight else 0.0
    return hv > 0 and abs(hv - v) <= _CONVEX_RTOL * hv


def fcl_shapes(mesh: trimesh.Trimesh) -> list[tuple[fcl.CollisionGeometry, np.ndarray]]:
    """fcl geometries for a mesh: one per connected component, Convex when it is convex
    (and small, see ``_MAX_CONVEX_VERTICES``), else BVH.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        In the link frame.

    Returns
    -------
    list of (fcl.CollisionGeometry, (3,) float)
        Each piece with one of its vertices (for the inside test); empty for an empty mesh.
    """
    return [(_fcl_shape(p), np.array(p.vertices[0], dtype=float)) for p in _pieces(mesh)]


def _pieces(mesh: trimesh.Trimesh | None) -> list[trimesh.Trimesh]:
    """The mesh's connected components (none for an empty mesh)."""
    if mesh is None or len(mesh.faces) == 0:
        return []
    return mesh.split(only_watertight=False) if mesh.body_count > 1 else [mesh]


def _fcl_shape(piece: trimesh.Trimesh) -> fcl.CollisionGeometry:
    return convex_shape(piece) if _is_convex(piece) else bvh(piece.vertices, piece.faces)


def enclosing_vertices(vertices: np.ndarray, planes: int = 14, pad: float = 1e-7) -> np.ndarray:
    """Vertices of a convex polytope containing the hull of ``vertices``, with fewer of them.

    The intersection of ``planes`` of the hull's own facet half-spaces (pushed out by
    ``pad`` against rounding), spread by farthest-point sampling of their normals: any
    such intersection contains the hull. A 64-vertex cylinder becomes a 24-vertex
    prism on 12 of its 32 sides, at most 1.2 mm outside it on a 20 mm radius. The
    vertices themselves when there are already few, or when the planes do not close.
    """
    v = np.asarray(vertices, dtype=float).reshape(-1, 3)
    if len(v) <= 2 * planes:
        return v
    try:
        hull = ConvexHull(v)
    except QhullError:  # flat: keep every vertex
        return v
    eq = hull.equations
    _, first = np.unique(np.round(eq[:, :3], 6), axis=0, return_index=True)  # one per facet plane
    eq = eq[np.sort(first)]
    n = eq[:, :3]
    chosen = [int(np.argmax(np.abs(n[:, 2])))]
    while len(chosen) < min(planes, len(eq)):
        cos = (n @ n[chosen].T).max(axis=1)
        cos[chosen] = np.inf
        chosen.append(int(np.argmin(cos)))
    hs = eq[chosen].copy()
    hs[:, 3] -= pad
    try:
        out = HalfspaceIntersection(hs, v.mean(axis=0)).intersections
    except (QhullError, ValueError):
        return v
    if not np.all(np.isfinite(out)) or np.abs(out).max() > 10.0 * np.abs(v).max() + 1.0 or len(out) >= len(v):
        return v
    return np.unique(np.round(out, 12), axis=0)


@dataclass
class LinkGeometry:
    """A link's collision geometry as reusable fcl objects.

    Attributes
    ----------
    name : str
    mesh : trimesh.Trimesh
        Collision geometry in the link frame.
    vertices : (v, 3) float
        Convex-hull vertices of ``mesh`` (link frame): enough for table clearance,
        since the lowest point of a body lies on its hull.
    objects : list of fcl.CollisionObject
        One per convex or BVH piece, moved together by :meth:`set_transform`.
    radius : float
        Largest distance of a vertex from the link frame's origin (m).
    probes : (k, 3) float
        One vertex of each piece (link frame), for the inside test.
    meshes : list of fcl.CollisionObject
        The pieces as BVH meshes, for the exact distance to the object's mesh: fcl's
        triangle-triangle distances are exact and, against a Convex piece's GJK per
        triangle, up to three times faster (64-vertex cylinders). Placed lazily.
    outer : (w, 3) float
        Vertices of a polytope with a few of the hull's facet planes
        (:func:`enclosing_vertices`): it contains the link, with fewer vertices, for
        the bounds that only need something containing it (k-DOP travel windows).
    """

    name: str
    mesh: trimesh.Trimesh
    vertices: np.ndarray
    objects: list
    radius: float
    probes: np.ndarray
    outer: np.ndarray | None = None
    meshes: list | None = None

    def __post_init__(self):
        if self.outer is None:
            self.outer = enclosing_vertices(self.vertices)

    @classmethod
    def from_mesh(cls, name: str, mesh: trimesh.Trimesh) -> "LinkGeometry":
        parts = _pieces(mesh)
        shapes = [_fcl_shape(p) for p in parts]
        objects = [fcl.CollisionObject(s, fcl.Transform()) for s in shapes]
        probes = np.array([p.vertices[0] for p in parts], dtype=float).reshape(-1, 3)
        meshes = [o if isinstance(s, fcl.BVHModel) else fcl.CollisionObject(bvh(p.vertices, p.faces), fcl.Transform())
                  for s, o, p in zip(shapes, objects, parts)]
        if len(mesh.vertices) >= 4:
            try:
                verts = np.asarray(mesh.convex_hull.vertices, dtype=float)
            except Exception:  # flat link: keep every vertex
                verts = np.asarray(mesh.vertices, dtype=float)
        else:
            verts = np.asarray(mesh.vertices, dtype=float).reshape(-1, 3)
        radius = float(np.linalg.norm(verts, axis=1).max()) if len(verts) else 0.0
        return cls(name, mesh, verts, objects, radius, probes, meshes=meshes)

    @property
    def empty(self) -> bool:
        return not self.objects

    def set_transform(self, T: np.ndarray) -> None:
        """Place the link: ``T`` (4, 4) link frame -> query frame."""
        self.transform = T
        self.placed = None  # the hull vertices in the query frame, made when first asked
        self.tf = tf = fcl.Transform(T[:3, :3], T[:3, 3])
        for o in self.objects:
            o.setTransform(tf)


def hand_geometry(hand, links=None) -> dict[str, LinkGeometry]:
    """:class:`LinkGeometry` of every link of ``hand`` that has collision geometry.

    Parameters
    ----------
    hand : graspqm.hands.HandModel
    links : iterable of str, optional
        Default every link of the URDF.
    """
    out = {}
    for ln in links if links is not None else hand.link_names:
        geo = LinkGeometry.from_mesh(ln, hand.link_meshes(ln))
        if not geo.empty:
            out[ln] = geo
    return out
