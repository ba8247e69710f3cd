"""Collision and distance queries between a hand's links and an object, through python-fcl.

The object is one fcl BVH mesh (its nearest points lie on the real surface, and the
triangle index gives the mesh's face normal there). Each link is one or more fcl
shapes made once from :meth:`graspqm.hands.HandModel.link_meshes` (:mod:`graspqm.geometry`): a convex piece
(every URDF primitive, and each convex component of a user's mesh) becomes an
``fcl.Convex`` (GJK, about 20 us per distance query), a non-convex piece a BVH.
Queries only move shapes (``setTransform``); nothing is built per query.

A BVH mesh tests surface triangles only, so a link wholly inside the object reports
no collision (docs/simulation.md, "The world"). :meth:`ObjectCollider.collides` therefore adds an inside
test: a link that does not cross the surface is either wholly outside or wholly
inside, and one of its vertices tells which (ray parity, ``trimesh.Trimesh.contains``).

All queries are in one common frame (the candidate sampler uses the palm frame): the
object's pose in that frame is set with :meth:`ObjectCollider.set_pose`, each link's
with :meth:`LinkGeometry.set_transform`.

Cheap lower bounds come first (``ObjectCollider.distance(coarse=True)``): the object's
convex hull through a GJK direction verified by a support gap (the box's when the
object has no hull), exact where the hull's nearest point lies on a mesh face, and
the BVH mesh only near the object elsewhere. :func:`kdop_sweep` bounds, for many
translating links at once, the travel in which they can touch the object at all;
:meth:`ObjectCollider.first_hits` casts rays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import fcl
import numpy as np
import trimesh

from .geometry import LinkGeometry, bvh, convex_shape

_NAN3 = np.full(3, np.nan)
_NAN3.setflags(write=False)


#: Collision request with contacts (penetration depths), shared by the depth queries.
_DEPTH_REQUEST = fcl.CollisionRequest(num_max_contacts=64, enable_contact=True)


def penetration_depth(objects_a, objects_b) -> float:
    """Largest penetration depth fcl reports between two sets of placed fcl objects (m, 0 if apart)."""
    depth = 0.0
    for oa in objects_a:
        for ob in objects_b:
            res = fcl.CollisionResult()
            if fcl.collide(oa, ob, _DEPTH_REQUEST, res):
                depth = max(depth, max((c.penetration_depth for c in res.contacts), default=0.0))
    return float(depth)


def _placed(link) -> np.ndarray:
    """The link's (or sweep's) hull vertices in the query frame, cached until it moves."""
    v = getattr(link, "placed", None)
    if v is None:
        T = getattr(link, "transform", None)
        v = link.vertices if T is None else link.vertices @ T[:3, :3].T + T[:3, 3]
        link.placed = v
    return v


@dataclass
class _HullOnMesh:
    """Where the object's convex hull is the mesh itself: per hull facet (unit normal,
    plane offset) the mesh faces lying in its plane (CSR: ``faces[start[f]:start[f + 1]]``),
    and per mesh face its first corner and the map from a point's offset to that corner
    onto (u, v, height) in the triangle (barycentric u, v of the other two corners)."""

    normals: np.ndarray
    offsets: np.ndarray
    start: np.ndarray
    faces: np.ndarray
    corner: np.ndarray
    maps: np.ndarray

    @classmethod
    def of(cls, mesh: trimesh.Trimesh) -> "_HullOnMesh":
        hull = mesh.convex_hull
        normals = np.asarray(hull.face_normals, dtype=float)
        offsets = np.einsum("fi,fi->f", normals, np.asarray(hull.triangles, dtype=float)[:, 0])
        tri = np.asarray(mesh.triangles, dtype=float)
        fn = np.asarray(mesh.face_normals, dtype=float)
        tol = 1e-9 * max(float(np.linalg.norm(mesh.extents)), 1e-12)
        # a mesh face lies in a hull facet's plane: same normal, every corner on the plane
        # (a planar quad may be split along the other diagonal in the hull, so the
        # triangles themselves need not match)
        m, h = np.nonzero(fn @ normals.T > 1.0 - 1e-9)  # parallel pairs (few)
        on = np.all(np.abs(np.einsum("pki,pi->pk", tri[m], normals[h]) - offsets[h, None]) <= tol, axis=1)
        m, h = m[on], h[on]
        order = np.argsort(h, kind="stable")
        m, h = m[order], h[order]
        start = np.searchsorted(h, np.arange(len(normals) + 1))
        frames = np.stack([tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], fn], axis=-1)  # columns
        keep = np.abs(np.linalg.det(frames)) > 1e-18  # a sliver triangle cannot be used
        maps = np.zeros_like(frames)
        maps[keep] = np.linalg.inv(frames[keep])
        return cls(normals, offsets, start, m.astype(int), tri[:, 0].copy(), maps)

    def face_at(self, p: np.ndarray) -> int:
        """The mesh face containing hull point ``p`` (object frame), -1 if none."""
        f = int(np.argmax(self.normals @ p - self.offsets))  # the facet p lies on
        cand = self.faces[self.start[f]:self.start[f + 1]]
        if cand.size == 0:
            return -1
        uvh = (self.maps[cand] @ (p - self.corner[cand])[:, :, None])[:, :, 0]
        inside = (uvh[:, 0] >= -1e-9) & (uvh[:, 1] >= -1e-9) & (uvh[:, 0] + uvh[:, 1] <= 1.0 + 1e-9)
        return int(cand[np.argmax(inside)]) if inside.any() else -1


def fibonacci_sphere(n: int) -> np.ndarray:
    """``n`` evenly spread unit vectors (n, 3): the Fibonacci (golden-angle) lattice."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.column_stack((r * np.cos(phi), r * np.sin(phi), z))


def kdop_axes(n: int = 32) -> np.ndarray:
    """``n`` directions spread over a hemisphere (n, 3): with both signs, the 2n face normals
    of a k-DOP. The upper half (z > 0) of a 2n-point Fibonacci lattice."""
    return fibonacci_sphere(2 * n)[:n]


def kdop_sweep(lo: np.ndarray, hi: np.ndarray, rate: np.ndarray, fixed_lo: np.ndarray,
               fixed_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The travel interval in which a translating convex set can meet a fixed one.

    On each axis the moving set's projection ``[lo + t rate, hi + t rate]`` overlaps the
    fixed set's ``[fixed_lo, fixed_hi]`` for one interval of travel t; two convex sets
    can only touch where every axis overlaps (no separating axis), so the intersection
    ``[enter, leave]`` of those intervals contains every touching t. ``enter`` is
    therefore a lower bound of the first touch, and ``enter > leave`` means they never
    touch. Exact for the k-DOPs of both sets along the axes, a bound for anything inside.

    Parameters
    ----------
    lo, hi : (..., A) float
        Smallest and largest projection of the moving set on each axis at t = 0.
    rate : (..., A) float
        The motion direction projected on each axis (d projection / d t).
    fixed_lo, fixed_hi : (A,) float

    Returns
    -------
    enter, leave : (...) float, -inf / inf where unbounded.
    """
    overlap = (hi >= fixed_lo) & (lo <= fixed_hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (fixed_lo - hi) / rate  # where the moving max reaches the fixed min
        b = (fixed_hi - lo) / rate  # where the moving min leaves the fixed max
    still_lo = np.where(overlap, -np.inf, np.inf)
    lower = np.where(rate > 0, a, np.where(rate < 0, b, still_lo))
    upper = np.where(rate > 0, b, np.where(rate < 0, a, -still_lo))
    return lower.max(axis=-1), upper.min(axis=-1)


@dataclass
class Proximity:
    """Result of a distance query, in the query frame.

    Attributes
    ----------
    distance : float
        m; 0 when touching or crossing.
    point : (3,) float
        Nearest point ON THE OBJECT (on its bounding box for a coarse answer).
    link_point : (3,) float
        Nearest point on the link.
    face : int
        Object triangle ``point`` lies on; -1 for a coarse (box) answer.
    colliding : bool
        The link crosses the surface (fcl reports a negative distance).
    """

    distance: float
    point: np.ndarray
    link_point: np.ndarray
    face: int
    colliding: bool = False


class ObjectCollider:
    """An object mesh as an fcl BVH, with an inside test for links that do not cross its surface.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Object mesh (object frame). Watertight for the inside test to be exact.
    """

    #: Below this bounding-box distance (m) :meth:`distance` asks the convex hull.
    coarse_switch = 0.01
    #: Below this convex-hull distance (m) :meth:`distance` asks the exact mesh. Above the
    #: contact tolerance (1 mm), so every contact is read from the mesh.
    hull_switch = 0.003

    def __init__(self, mesh: trimesh.Trimesh):
        self.mesh = mesh
        self.face_normals = np.asarray(mesh.face_normals, dtype=float)
        self.object = fcl.CollisionObject(bvh(mesh.vertices, mesh.faces), fcl.Transform())
        # The oriented bounding box and the convex hull contain the mesh, so their
        # distances are lower bounds of the mesh's: safe advancement steps, at a few
        # microseconds a query where a BVH query costs 20-150 (see hull_bound).
        obb = mesh.bounding_box_oriented
        self._box_in_object = np.asarray(obb.primitive.transform, dtype=float)
        self.box = fcl.CollisionObject(fcl.Box(*np.asarray(obb.primitive.extents, dtype=float)), fcl.Transform())
        self._box_vertices = np.asarray(obb.vertices, dtype=float)
        try:
            self.hull = fcl.CollisionObject(convex_shape(mesh), fcl.Transform())
            self._hull_vertices = np.asarray(mesh.convex_hull.vertices, dtype=float)
            self._hull_faces = _HullOnMesh.of(mesh)
        except Exception:  # qhull fails on a flat mesh: no hull tier
            self.hull = None
        self._dreq = fcl.DistanceRequest(enable_nearest_points=True)
        self._breq = fcl.DistanceRequest()
        self._ray_request = fcl.CollisionRequest(num_max_contacts=64, enable_contact=True)
        self._triangles = np.asarray(mesh.triangles, dtype=float)
        self._cbool = fcl.CollisionRequest()
        # The object's k-DOP (its box axes and 32 spread directions, both signs): where a
        # translating link can first touch it, for all candidates at once (kdop_sweep).
        self.dop_axes = np.vstack([self._box_in_object[:3, :3].T, kdop_axes(32)])
        proj = np.asarray(mesh.vertices, dtype=float) @ self.dop_axes.T
        self.dop_lo, self.dop_hi = proj.min(axis=0), proj.max(axis=0)
        self.set_pose(np.eye(4))

    def set_pose(self, T: np.ndarray) -> None:
        """Place the object: ``T`` (4, 4) object frame -> query frame."""
        self.pose = np.asarray(T, dtype=float)
        self._placed_targets: dict[str, np.ndarray] = {}  # vertices in the query frame, made when first asked
        tf = fcl.Transform(self.pose[:3, :3], self.pose[:3, 3])
        self.object.setTransform(tf)
        if self.hull is not None:
            self.hull.setTransform(tf)
        self._box_placed = False  # the bounding box follows the pose lazily (_box)

    def _box(self):
        """The object's bounding box as an fcl object, placed at the current pose."""
        if not self._box_placed:
            B = self.pose @ self._box_in_object
            self.box.setTransform(fcl.Transform(B[:3, :3], B[:3, 3]))
            self._box_placed = True
        return self.box

    def _query(self, target, link: LinkGeometry, mesh: bool) -> Proximity:
        best_d, best_res = np.inf, None
        pieces = getattr(link, "meshes", None) or link.objects
        if pieces is not link.objects:  # the BVH pieces follow the link only when asked
            for o in pieces:
                o.setTransform(link.tf)
        for o in pieces:
            res = fcl.DistanceResult()
            # Object first: python-fcl then returns the object's nearest point first and
            # its triangle in b1, for Convex and BVH links alike.
            d = float(fcl.distance(target, o, self._dreq, res))
            # Crossing shapes: fcl answers -1 for convex pieces and 0 for BVH-BVH pairs.
            if d <= 0:
                return Proximity(0.0, _NAN3, _NAN3, -1, True)
            if d < best_d:
                best_d, best_res = d, res
        if best_res is None:
            return Proximity(np.inf, _NAN3, _NAN3, -1)
        p = best_res.nearest_points
        return Proximity(best_d, np.asarray(p[0], dtype=float), np.asarray(p[1], dtype=float),
                         int(best_res.b1) if mesh else -1)

    def lower_bound(self, link: LinkGeometry) -> Proximity:
        """A lower bound of the link's distance from the object through its oriented bounding box (m)."""
        return self._support_bound("box", self._box(), self._box_vertices, link)

    def hull_bound(self, link: LinkGeometry) -> Proximity:
        """A lower bound of the link's distance from the object through its convex hull (m; 0 inside the hull)."""
        return self._support_bound("hull", self.hull, self._hull_vertices, link)

    def _support_bound(self, name: str, target, target_vertices: np.ndarray, link) -> Proximity:
        """Distance from ``link`` to a convex ``target`` containing the object, verified to be a lower bound.

        fcl's GJK may stop early and overestimate (by up to 10 mm on hulls of hundreds
        of vertices, 0.4 mm on a box against a 32-vertex cylinder, in our tests), so its
        answer is used only for its direction n: the gap between the link's and the
        target's supports along n is a true lower bound (a projection never lengthens a
        distance), and equals the distance when GJK converged (within 0.2 mm in 99.9 % of
        our hull tests). A few microseconds of GJK and two small products, against
        20-150 us for the mesh. ``target_vertices``: the target's vertices, object frame,
        placed in the query frame once per pose (cached under ``name``).
        """
        # (the hot path of every approach and closing round: scalar Python where numpy's
        # per-call cost would dominate)
        best_d, best_res = math.inf, None
        for o in getattr(link, "convex", None) or link.objects:
            res = fcl.DistanceResult()
            d = float(fcl.distance(target, o, self._dreq, res))
            if d <= 0:
                return Proximity(0.0, _NAN3, _NAN3, -1)
            if d < best_d:
                best_d, best_res = d, res
        if best_res is None:
            return Proximity(math.inf, _NAN3, _NAN3, -1)
        p_obj, p_link = best_res.nearest_points
        n = p_link - p_obj
        nn = float(n.dot(n))
        if nn <= 0.0:
            return Proximity(0.0, _NAN3, _NAN3, -1)
        # the supports along n of both vertex sets, in the query frame
        placed = self._placed_targets.get(name)
        if placed is None:
            placed = self._placed_targets[name] = target_vertices @ self.pose[:3, :3].T + self.pose[:3, 3]
        gap = (min((_placed(link) @ n).tolist()) - float((placed @ n).max())) / math.sqrt(nn)
        return Proximity(min(max(gap, 0.0), best_d), p_obj, p_link, -1)

    def _on_mesh(self, hull: Proximity) -> Proximity | None:
        """The exact mesh answer from a hull answer, when the hull's nearest point lies on a
        mesh face (where the object is convex the hull's facets are its faces): the mesh
        contains that point, so its distance lies between the verified bound and the
        point's distance; within 1 um of each other, the bound is the answer (never above
        the exact one). None otherwise."""
        if not (hull.distance > 0.0 and math.isfinite(float(hull.point.sum()))):
            return None
        gap = hull.link_point - hull.point
        upper = math.sqrt(float(gap.dot(gap)))
        if upper - hull.distance > 1e-6:
            return None
        P = self.pose
        face = self._hull_faces.face_at((hull.point - P[:3, 3]) @ P[:3, :3])  # object frame
        if face < 0:
            return None
        return Proximity(hull.distance, hull.point, hull.link_point, face)

    def kdop_gap(self, points: np.ndarray) -> np.ndarray:
        """A lower bound of the distance (m) from the convex hull of ``points`` (..., v, 3;
        object frame) to the object, for many sets at once: the widest gap between their
        projections on one of the object's k-DOP axes (unit vectors, so a gap along one
        never exceeds the distance); 0 where the k-DOPs overlap. Numpy only: about a
        microsecond per set, against 15-20 us for :meth:`apart`."""
        P = points @ self.dop_axes.T  # (..., v, A)
        gap = np.maximum(self.dop_lo - P.max(axis=-2), P.min(axis=-2) - self.dop_hi)
        return np.maximum(gap.max(axis=-1), 0.0)

    def apart(self, link, limit: float) -> bool:
        """True when a cheap lower bound (the hull's, else the box's) already puts ``link``
        farther than ``limit`` from the object; False means only that the exact query must decide."""
        if self.hull is not None:
            return self.hull_bound(link).distance > limit
        return self.lower_bound(link).distance > limit

    def _bounded(self, link: LinkGeometry, box: Proximity | None = None, from_hull: bool = True) -> Proximity:
        """The cheapest answer good enough: ``box`` (a lower bound, optional) beyond
        coarse_switch; the hull bound beyond hull_switch (without a hull, the box's beyond
        coarse_switch); else the exact distance (from the hull where it is the mesh and
        ``from_hull``, else from the mesh). The hull bound costs about what the box's
        does and is tighter, so with a hull the box is not asked."""
        if box is not None and box.distance > self.coarse_switch:
            return box
        if self.hull is None and box is None:
            box = self.lower_bound(link)
            if box.distance > self.coarse_switch:
                return box
        if self.hull is not None:
            hull = self.hull_bound(link)
            if hull.distance > self.hull_switch:
                return hull
            on_mesh = self._on_mesh(hull) if from_hull else None
            if on_mesh is not None:
                return on_mesh
        return self._query(self.object, link, mesh=True)

    def distance(self, link: LinkGeometry, coarse: bool = False, from_hull: bool = True) -> Proximity:
        """Smallest distance from the link (at its current transform) to the object surface.

        Parameters
        ----------
        coarse : bool
            Far from the object return a lower bound (``face`` -1): the box distance
            beyond :attr:`coarse_switch`, the hull bound beyond :attr:`hull_switch`;
            enough to advance safely, and much faster.
        from_hull : bool
            With ``coarse``, let the exact answer near the object come from the hull
            where the hull is the mesh (:meth:`_on_mesh`): same distance, but on a flat
            contact patch its nearest point may be another point of the patch than the
            mesh query's. False where the point is kept (contacts).
        """
        if coarse:
            return self._bounded(link, None, from_hull)
        return self._query(self.object, link, mesh=True)

    def min_distance(self, links) -> float:
        """Smallest distance over several links (m; 0 when one crosses the surface).

        Bounding-box distances first (cheap lower bounds); the exact mesh only for
        links whose box distance is within :attr:`coarse_switch`.
        """
        best, near = np.inf, []
        for link in links:
            dl = np.inf
            for o in link.objects:
                dl = min(dl, float(fcl.distance(self._box(), o, self._breq, fcl.DistanceResult())))
            if dl <= self.coarse_switch:
                near.append(link)
            else:
                best = min(best, dl)
        for link in near:
            for o in link.objects:
                d = float(fcl.distance(self.object, o, self._breq, fcl.DistanceResult()))
                if d <= 0:
                    return 0.0
                best = min(best, d)
        return best

    def nearest(self, links, bounds: np.ndarray | None = None, measured: np.ndarray | None = None,
                place=None) -> Proximity:
        """The closest of several links (coarse answers far away, as in :meth:`distance`).

        Branch and bound: every link's bounding-box distance first (a few microseconds
        each), then the finer answers in increasing box order, only while a box
        distance is below the best found so far; a link whose box is already farther
        cannot be the nearest. Same answer as querying every link, with a fraction of
        the mesh queries (tens of microseconds each). ``bounds`` (one per link), when
        given, replace the box distances: any lower bounds known without a query.
        ``measured`` (one per link), when given, receives the distance (or finer lower
        bound) of every link that was queried; the others are left as they are.
        ``place(k)``, when given, is called before link k is first queried (to place
        links lazily; with ``bounds`` only).
        """
        if bounds is None:
            boxes = sorted(((self.lower_bound(link), k) for k, link in enumerate(links)),
                           key=lambda bk: bk[0].distance)
        else:  # the bounds as answers, made only for the links that get that far
            boxes = ((max(float(bounds[k]), 0.0), k) for k in np.argsort(bounds).tolist())
        best = Proximity(np.inf, _NAN3, _NAN3, -1)
        for box, k in boxes:
            if (box.distance if isinstance(box, Proximity) else box) >= best.distance:
                break
            if not isinstance(box, Proximity):
                box = Proximity(box, _NAN3, _NAN3, -1)
                if place is not None:
                    place(k)
            prox = self._bounded(links[k], box)
            if measured is not None and prox is not box:
                measured[k] = prox.distance
            if prox.colliding:
                return prox
            if prox.distance < best.distance:
                best = prox
        return best

    def first_hits(self, origins: np.ndarray, directions: np.ndarray, length: float) -> np.ndarray:
        """Where rays first cross the object's surface: (n,) distance along each unit
        direction from its origin (object frame), inf when none within ``length``.

        fcl finds the triangles a thin box around each ray touches (its BVH does the
        culling); the exact ray-triangle intersection (Moller-Trumbore) of those gives the
        distance. A ray crossing a triangle always touches the box around it, so no
        crossing is missed (up to the 64 contacts fcl reports per ray).
        """
        origins = np.asarray(origins, dtype=float).reshape(-1, 3)
        directions = np.asarray(directions, dtype=float).reshape(-1, 3)
        out = np.full(len(origins), np.inf)
        if len(origins) == 0:
            return out
        ray = fcl.Box(2e-6, 2e-6, float(length))  # along z, centred
        helper = np.where(np.abs(directions[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        x = np.cross(helper, directions)
        x /= np.linalg.norm(x, axis=1, keepdims=True)
        frames = np.stack([x, np.cross(directions, x), directions], axis=-1)  # columns: z -> direction
        centres = origins + 0.5 * length * directions
        self.object.setTransform(fcl.Transform())
        pairs = []
        try:
            for i in range(len(origins)):
                res = fcl.CollisionResult()
                fcl.collide(self.object, fcl.CollisionObject(ray, fcl.Transform(frames[i], centres[i])),
                            self._ray_request, res)
                pairs.extend((i, c.b1) for c in res.contacts)
        finally:
            self.object.setTransform(fcl.Transform(self.pose[:3, :3], self.pose[:3, 3]))
        if not pairs:
            return out
        r, f = np.array(pairs).T
        tri = self._triangles[f]
        o, d = origins[r], directions[r]
        v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        p = np.cross(d, e2)
        det = np.einsum("fi,fi->f", p, e1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            s = o - v0
            u = np.einsum("fi,fi->f", s, p) * inv
            q = np.cross(s, e1)
            v = np.einsum("fi,fi->f", q, d) * inv
            t = np.einsum("fi,fi->f", q, e2) * inv
        ok = (np.abs(det) > 1e-18) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= length)
        np.minimum.at(out, r[ok], t[ok])
        return out

    def crosses_surface(self, link: LinkGeometry) -> bool:
        """True when the link's geometry intersects the object's surface triangles."""
        return any(fcl.collide(self.object, o, self._cbool, fcl.CollisionResult()) for o in link.objects)

    def penetration(self, link: LinkGeometry) -> float:
        """Largest penetration depth fcl reports between the link and the surface (m, 0 if none)."""
        return penetration_depth([self.object], link.objects)

    def surface_contact(self, link: LinkGeometry) -> Proximity:
        """For a link crossing the surface: the surface point nearest fcl's contact points.

        Returns a :class:`Proximity` with distance 0 and ``colliding`` True; ``face`` -1
        when fcl reports no contact point.
        """
        pos = []
        for o in link.objects:
            res = fcl.CollisionResult()
            if fcl.collide(self.object, o, _DEPTH_REQUEST, res):
                pos.extend(np.asarray(c.pos, dtype=float) for c in res.contacts)
        if not pos:
            return Proximity(0.0, np.full(3, np.nan), np.full(3, np.nan), -1, True)
        c = np.mean(pos, axis=0)
        inv = np.linalg.inv(self.pose)
        local = inv[:3, :3] @ c + inv[:3, 3]
        closest, _, tri = trimesh.proximity.closest_point(self.mesh, local[None])
        point = self.pose[:3, :3] @ closest[0] + self.pose[:3, 3]
        return Proximity(0.0, point, c, int(tri[0]), True)

    def inside(self, points: np.ndarray) -> np.ndarray:
        """Which points (n, 3) of the query frame lie inside the object: (n,) bool."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        if len(pts) == 0:
            return np.zeros(0, dtype=bool)
        inv = np.linalg.inv(self.pose)
        local = pts @ inv[:3, :3].T + inv[:3, 3]
        return np.asarray(self.mesh.contains(local), dtype=bool)

    def collides(self, link: LinkGeometry, T: np.ndarray | None = None) -> bool:
        """Whether the link at ``T`` (or its current transform) collides, a link wholly inside included.

        Parameters
        ----------
        link : LinkGeometry
        T : (4, 4) float, optional
            Link frame -> query frame; sets the link's transform when given.
        """
        if T is not None:
            link.set_transform(T)
        if self.crosses_surface(link):
            return True
        if T is None:
            t = link.objects[0].getTransform()
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = t.getRotation(), t.getTranslation()
        # No surface crossing: each piece is wholly outside or wholly inside; one vertex decides.
        v = link.probes @ T[:3, :3].T + T[:3, 3]
        return bool(self.inside(v).any())
