"""Kinematic closing of a hand's fingers onto a fixed object.

Which joints move, and which stop when a link touches, is the hand's closing rule
(:mod:`graspqm.planning.closing_rule`, chosen by the sidecar's ``closing.strategy``): the same
rule the physics controller follows (:mod:`graspqm.simulation.controller`). Here a link
touches when it comes within ``tol`` of the object, which never moves.

How a joint advances: conservative advancement, not fixed steps. With d the fcl
distance from a moving link to the object and L a bound on how fast any point of that
link moves per unit of the closing parameter (the sum over the moving joints of
rate x lever arm, the lever arm bounded by the chain's joint offsets plus the link's
radius), advancing by d / L cannot reach the object. A few such steps bring each link
within ``tol`` (0.5 mm by default), which counts as touching. Joint limits cap a step.
The hand never penetrates the object, and a finger never tunnels through a thin wall.
Finger-finger collisions do not stop a finger (the object is what stops it); the planner
rejects a closed hand whose fingers overlap (graspqm.planning.candidates, ``self_collision``).

Before closing, :meth:`ClosingStrategy.reachable` says which finger links could touch
the object at all: every joint moves monotonically from its open value toward one
limit, so a link's whole closing sweep lies in the convex hull of the link sampled
over that box of joint values (plus a small bound for the arcs between samples). A
link whose sweep hull stays clear of the object cannot touch it, whatever the
strategy; a candidate that cannot reach two contacts needs no closing, and the
closing does not measure the links that cannot reach (``close(..., reach=...)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import fcl
import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ..collision import ObjectCollider
from ..geometry import LinkGeometry, bvh
from ..kinematics import fk
from .closing_rule import ClosingRule, ancestor_joints, make_rule, pressing_joints

#: Links within this distance (m) of the object count as touching and stop closing.
TOUCH_TOL = 5e-4

#: Largest motion (m) a guessed step may take beyond the conservative bound: thinner
#: than any finger link plus object wall, so no link can pass through a wall unseen.
GUARD = 8e-3


@dataclass
class Chain:
    """One finger as the closing engine sees it.

    Attributes
    ----------
    name : str
    q_index : (m,) int
        The finger's joints (columns of q), base -> tip.
    links : tuple of str, (n_l,)
        The finger's links, base -> tip.
    moves : (n_l, m) bool
        ``moves[k, i]``: joint i moves link k.
    lever : (n_l, m) float
        Bound on the speed of any point of link k per unit speed of joint i
        (m/rad for revolute joints, 1 for prismatic).
    rates : (m,) float
        Signed joint speed per unit of the closing parameter (the sign closes).
    lower, upper : (m,) float
        Joint limits.
    child : tuple of str, (m,)
        Each joint's child link (its frame carries the joint axis).
    axis : (m, 3) float
        Joint axes in the child link's frame.
    prismatic : (m,) bool
    """

    name: str
    q_index: np.ndarray
    links: tuple
    moves: np.ndarray
    lever: np.ndarray
    rates: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    child: tuple = ()
    axis: np.ndarray | None = None
    prismatic: np.ndarray | None = None


#: Joint-value spacing of the sweep samples: 10 deg (revolute), 5 mm (prismatic).
SWEEP_STEP = (np.radians(10.0), 5e-3)


@dataclass
class Sweep:
    """Where one link can be while its finger closes from one open configuration (palm frame).

    ``objects``: an fcl BVH of the hull's surface (the :class:`LinkGeometry` interface of
    the collider's queries); ``equations`` (f, 4) its facets (inside: n.x + b <= 0);
    ``margin`` (m) bounds how far the true sweep bulges beyond the sampled hull;
    ``vertices`` (v, 3) the hull's vertices and ``convex`` the hull as fcl.Convex, for
    the collider's cheap lower bound (:meth:`ObjectCollider.hull_bound`).
    """

    objects: list
    equations: np.ndarray
    margin: float
    vertices: np.ndarray | None = None
    convex: list | None = None


@dataclass
class ClosingResult:
    """``q`` (g, n_q) joint values after closing; ``iterations`` (g,) advancement rounds used;
    ``touched`` (g, n_links) bool, per finger link in :attr:`ClosingStrategy.link_order`;
    ``on_table`` (g,) bool, a link stopped within ``tol`` of the candidate's table (only
    with ``tables``)."""

    q: np.ndarray
    iterations: np.ndarray
    touched: np.ndarray
    on_table: np.ndarray


@dataclass
class _StepPlan:
    """What one round of a finger needs for one set of active joints (cached per set):
    the active joints (positions in the chain, columns of q, signed rates, limits), the
    links they move, each link's speed bound (sum of lever arm x |rate|, at least 1e-12),
    and per link the active joints that move it (chain position)."""

    joints: list
    columns: list
    rates: list
    lower: list
    upper: list
    links: list
    bounds: list
    movers: list


def _config_key(q: np.ndarray) -> bytes:
    """The cache key of an open joint configuration (to 1e-9)."""
    return np.round(np.asarray(q, dtype=float), 9).tobytes()


class ClosingStrategy:
    """Close a hand's fingers onto a fixed object, following the hand's closing rule.

    Parameters
    ----------
    hand : graspqm.hands.HandModel
    geometry : dict of str to LinkGeometry
        Collision geometry of the hand's links (:func:`graspqm.geometry.hand_geometry`).
    tol : float
        Distance (m) at which a link counts as touching.
    max_iter : int
        Advancement rounds per candidate; a finger still moving then stops where it is
        (always collision-free).
    """

    def __init__(self, hand, geometry: dict[str, LinkGeometry], tol: float = TOUCH_TOL, max_iter: int = 60,
                 rule: ClosingRule | None = None):
        self.hand = hand
        self.rule = rule if rule is not None else make_rule(hand)
        self.name = self.rule.name
        self.geometry = geometry
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self._finger_index = {f.name: i for i, f in enumerate(self.rule.fingers)}
        self.chains = [self._chain(f) for f in hand.fingers.values()]
        self.link_order = [ln for ch in self.chains for ln in ch.links]
        self._sweeps: dict[bytes, dict[str, Sweep]] = {}
        self._stacks: dict[bytes, tuple] = {}
        self._plans: dict[tuple, _StepPlan] = {}

    # --- what the closing can reach ------------------------------------------------
    def sweeps(self, q_open: np.ndarray) -> dict[str, Sweep]:
        """The closing sweep of every finger link from ``q_open`` (n_q,), cached per value.

        Each joint of a finger moves from its open value toward the limit its rate
        points at (or stays, at rate 0), so the link's path lies in the image of that
        box of joint values. The box is sampled every :data:`SWEEP_STEP`; between
        samples the true position leaves the samples' hull by at most
        1/8 sum_ij M_ij h_i h_j, with h the spacings and M_ij a bound on the second
        derivatives (the lever arms for revolute joints, 1 for a revolute-prismatic
        pair, 0 for two prismatic ones); :attr:`Sweep.margin` is twice that.
        """
        q_open = np.asarray(q_open, dtype=float)
        key = _config_key(q_open)
        cached = self._sweeps.get(key)
        if cached is not None:
            return cached
        out: dict[str, Sweep] = {}
        for ch in self.chains:
            qi = q_open[ch.q_index]
            lo = np.where(ch.rates > 0, qi, np.where(ch.rates < 0, ch.lower, qi))
            hi = np.where(ch.rates > 0, ch.upper, np.where(ch.rates < 0, qi, qi))
            for k, ln in enumerate(ch.links):
                geo = self.geometry.get(ln)
                if geo is None or len(geo.vertices) == 0:
                    continue
                moving = ch.moves[k] & (hi - lo > 1e-12)
                step = np.where(ch.prismatic, SWEEP_STEP[1], SWEEP_STEP[0])
                n = np.where(moving, np.maximum(2, np.ceil((hi - lo) / step).astype(int) + 1), 1)
                axes = [np.linspace(lo[i], hi[i], n[i]) if moving[i] else np.array([qi[i]])
                        for i in range(len(qi))]
                grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(qi))
                q = np.repeat(q_open[None], len(grid), axis=0)
                q[:, ch.q_index] = grid
                F = fk(self.hand, q)[ln]
                pts = (np.einsum("nij,vj->nvi", F[:, :3, :3], geo.vertices) + F[:, None, :3, 3]).reshape(-1, 3)
                h = np.where(moving, (hi - lo) / np.maximum(n - 1, 1), 0.0)
                M = np.maximum.outer(ch.lever[k], ch.lever[k])
                M = np.where(np.logical_and.outer(ch.prismatic, ch.prismatic), 0.0,
                             np.where(np.logical_or.outer(ch.prismatic, ch.prismatic), 1.0, M))
                margin = 2.0 * float(h @ M @ h) / 8.0
                try:
                    hull = ConvexHull(pts)
                except QhullError:
                    # a flat sweep (a flat link that does not move, or moves in its plane): the
                    # link's mesh at every sample, with the motion between samples as margin
                    nv = len(geo.mesh.vertices)
                    verts = (np.einsum("nij,vj->nvi", F[:, :3, :3], geo.mesh.vertices) + F[:, None, :3, 3])
                    faces = (np.asarray(geo.mesh.faces)[None] + nv * np.arange(len(F))[:, None, None])
                    obj = fcl.CollisionObject(bvh(verts.reshape(-1, 3), faces.reshape(-1, 3)), fcl.Transform())
                    out[ln] = Sweep([obj], np.zeros((0, 4)), margin + float(ch.lever[k] @ h))
                    continue
                obj = fcl.CollisionObject(bvh(pts, hull.simplices), fcl.Transform())
                vi = np.unique(hull.simplices)
                faces = np.column_stack((np.full(len(hull.simplices), 3), np.searchsorted(vi, hull.simplices)))
                convex = fcl.CollisionObject(fcl.Convex(pts[vi], len(faces), faces.ravel()), fcl.Transform())
                out[ln] = Sweep([obj], hull.equations, margin, pts[vi], [convex])
        self._sweeps[key] = out
        return out

    def reachable(self, q_open: np.ndarray, object_poses: np.ndarray, collider: ObjectCollider,
                  tol: float, need: np.ndarray | None = None, counted: np.ndarray | None = None) -> np.ndarray:
        """Which finger links could come within ``tol`` of the object while closing.

        Parameters
        ----------
        q_open : (g, n_q) float
        object_poses : (g, 4, 4) float
            Object frame -> palm frame.
        collider : ObjectCollider
        tol : float
            m; a link this close at the end counts as in contact.
        need, counted : (g,) int and (len(link_order),) bool, optional
            A candidate is of use only with at least ``need`` reachable ``counted`` links.
            Where the cheap tests (k-DOP, hull bound) already leave fewer, its exact
            tests are skipped and its row is the cheap tests' answer: a superset of the
            exact one, with fewer than ``need`` counted links all the same.

        Returns
        -------
        (g, len(link_order)) bool
            False only where the link's sweep hull (plus its margin) stays more than
            ``tol`` from the object and does not contain it: that link cannot touch.
        """
        q_open = np.asarray(q_open, dtype=float).reshape(-1, self.hand.n_q)
        object_poses = np.asarray(object_poses, dtype=float).reshape(-1, 4, 4)
        out = np.zeros((len(q_open), len(self.link_order)), dtype=bool)
        counted = np.ones(len(self.link_order), dtype=bool) if counted is None else np.asarray(counted, bool)
        far = self._kdop_far(q_open, object_poses, collider, tol)
        probe = np.asarray(collider.mesh.vertices[0], dtype=float)
        for c in np.flatnonzero(~far.all(axis=1)):
            T = object_poses[c]
            collider.set_pose(T)
            sw = self.sweeps(q_open[c])
            # a cheap lower bound first: it keeps most of the links near the object out of reach
            maybe = [j for j, ln in enumerate(self.link_order)
                     if not far[c, j] and sw.get(ln) is not None
                     and not collider.apart(sw[ln], sw[ln].margin + tol)]
            if need is not None and counted[maybe].sum() < need[c]:
                out[c, maybe] = True
                continue
            inside_probe = T[:3, :3] @ probe + T[:3, 3]
            for j in maybe:
                s = sw[self.link_order[j]]
                # a boolean overlap test stops at the first crossing pair: far cheaper than a
                # distance between two BVHs, and most sweeps that reach the object cross it
                if collider.crosses_surface(s) or collider.min_distance([s]) <= s.margin + tol:
                    out[c, j] = True
                elif len(s.equations) and np.all(s.equations[:, :3] @ inside_probe + s.equations[:, 3] <= 0):
                    out[c, j] = True  # the object lies wholly inside the sweep
        return out

    def _kdop_far(self, q_open: np.ndarray, object_poses: np.ndarray, collider: ObjectCollider,
                  tol: float) -> np.ndarray:
        """(g, len(link_order)) bool: True where the sweep's k-DOP alone keeps it more than
        its margin + ``tol`` from the object (:meth:`ObjectCollider.kdop_gap`), for all
        candidates sharing an open configuration at once; the k-DOP of the sweep's
        bounding sphere first (one point per link). It decides about four in five of the
        links the exact test would otherwise query one by one."""
        far = np.zeros((len(q_open), len(self.link_order)), dtype=bool)
        R = np.swapaxes(object_poses[:, :3, :3], 1, 2)  # palm -> object
        x = -np.einsum("cij,cj->ci", R, object_poses[:, :3, 3])
        keys = [_config_key(q) for q in q_open]
        for key in dict.fromkeys(keys):
            cs = np.array([c for c, k in enumerate(keys) if k == key])
            V, margin, has, centre, radius = self._sweep_stack(q_open[cs[0]])
            if not has.any():
                continue
            limit = margin + tol
            ball = collider.kdop_gap((np.einsum("cij,lj->cli", R[cs], centre) + x[cs, None])[:, :, None])
            out = (ball - radius > limit) & has
            c_near, j_near = np.nonzero(~out & has)
            if c_near.size:
                pts = np.einsum("nij,nvj->nvi", R[cs][c_near], V[j_near]) + x[cs][c_near][:, None]
                out[c_near, j_near] = collider.kdop_gap(pts) > limit[j_near]
            far[cs] = out
        return far

    def _sweep_stack(self, q_open: np.ndarray):
        """The sweeps' hull vertices of every link of :attr:`link_order` in one array
        (links, v, 3; padded with a repeated vertex), their margins, which links have a
        hull, and each hull's bounding sphere (centre, radius): cached per open
        configuration, with :meth:`sweeps`."""
        key = _config_key(q_open)
        st = self._stacks.get(key)
        if st is None:
            sw = self.sweeps(q_open)
            verts = [getattr(sw.get(ln), "vertices", None) for ln in self.link_order]
            has = np.array([v is not None and len(v) > 0 for v in verts])
            V = np.zeros((len(verts), max([len(v) for v, h in zip(verts, has) if h], default=1), 3))
            margin = np.zeros(len(verts))
            for j, v in enumerate(verts):
                if has[j]:
                    V[j] = v[np.minimum(np.arange(V.shape[1]), len(v) - 1)]
                    margin[j] = sw[self.link_order[j]].margin
            centre = 0.5 * (V.min(axis=1) + V.max(axis=1))
            radius = np.linalg.norm(V - centre[:, None], axis=2).max(axis=1) * (1 + 1e-9) + 1e-12
            st = self._stacks[key] = (V, margin, has, centre, radius)
        return st

    # --- what the rule decides -------------------------------------------------
    def on_touch(self, chain: Chain, k: int, active: np.ndarray, pressing: np.ndarray | None = None) -> np.ndarray:
        """Joints still moving after link ``k`` of ``chain`` touched: (m,) bool (the rule's touch)."""
        return self.rule.touch(self._finger_index[chain.name], k, active, pressing)

    def _touch(self, ch: Chain, f: int, k: int, act: np.ndarray, near, frames, r: int, normal_speed):
        """Link ``k`` touched: the rule's new active set and its step plan. ``near``: the
        (point, inward normal) of each surface within tol, palm frame, or None when not
        known; a joint goes on only if it presses none of them (:func:`pressing_joints`).
        A link that keeps moving gets its normal speed under the joints still moving it."""
        pressing = None
        if near is not None:
            movers = [i for i in range(len(ch.q_index)) if act[i] and ch.moves[k, i]]
            pressing = np.zeros(len(ch.q_index), dtype=bool)
            for point, normal in near:
                if not movers:
                    break
                v = np.array([self._point_velocity(ch, [i], point, frames, r) for i in movers])
                pressing[movers] |= pressing_joints(v, normal)
        act = self.on_touch(ch, k, act, pressing)
        now = self._plan(f, ch, act)
        if near and now.movers[k]:
            point, normal = near[0]
            normal_speed[k] = float(normal @ self._point_velocity(ch, now.movers[k], point, frames, r))
        return act, now

    # --- shared machinery -------------------------------------------------------
    def _chain(self, finger) -> Chain:
        hand = self.hand
        names = hand.joint_names
        q_index = np.array([names.index(j) for j in finger.joints], dtype=int)
        types = [hand.joint(j).type for j in finger.joints]
        n_l, m = len(finger.links), len(finger.joints)
        moves = np.zeros((n_l, m), dtype=bool)
        lever = np.zeros((n_l, m))
        for k, ln in enumerate(finger.links):
            path = ancestor_joints(hand, ln)
            pnames = [j.name for j in path]
            geo = self.geometry.get(ln)
            radius = geo.radius if geo is not None else 0.0
            for i, jn in enumerate(finger.joints):
                if jn not in pnames:
                    continue
                moves[k, i] = True
                if types[i] == "prismatic":
                    lever[k, i] = 1.0
                else:
                    # The joint's axis passes through its child frame's origin; every
                    # point of link k is within the chain's offsets plus its radius of it.
                    below = path[pnames.index(jn) + 1:]
                    lever[k, i] = sum(float(np.linalg.norm(j.origin[:3, 3])) for j in below) + radius
        lim = hand.limits[q_index]
        joints = [hand.joint(j) for j in finger.joints]
        return Chain(finger.name, q_index, tuple(finger.links), moves, lever,
                     self.rule.fingers[self._finger_index[finger.name]].rates.copy(), lim[:, 0].copy(), lim[:, 1].copy(),
                     tuple(j.child for j in joints), np.array([j.axis for j in joints], dtype=float),
                     np.array([t == "prismatic" for t in types]))

    def close(self, q_open: np.ndarray, object_poses: np.ndarray, collider: ObjectCollider,
              reach: np.ndarray | None = None, tables: np.ndarray | None = None) -> ClosingResult:
        """Close every finger of g candidates.

        Parameters
        ----------
        q_open : (g, n_q) float
            Joint values at the grasp pose, fingers open.
        object_poses : (g, 4, 4) float
            Object frame -> palm frame of each candidate.
        collider : ObjectCollider
        reach : (g, len(link_order)) bool, optional
            :meth:`reachable` (with a tolerance of at least ``tol``): a link that cannot
            come within it of the object can neither touch nor limit a step, so it is not
            measured.
        tables : (g, 4) float, optional
            The table of each candidate in the palm frame, ``(n, d)`` with height
            ``n . x + d`` (n unit, up): a link stops where its lowest hull vertex comes
            within ``tol`` of the table, as at the object (the physics' fingers stall on the
            table). Every link is measured against it, whatever ``reach`` says.

        Returns
        -------
        ClosingResult
        """
        q = np.array(q_open, dtype=float, copy=True).reshape(-1, self.hand.n_q)
        g = len(q)
        active = []
        for ch in self.chains:
            qi = q[:, ch.q_index]
            room = np.where(ch.rates > 0, ch.upper - qi, qi - ch.lower)
            active.append((ch.rates != 0) & (room > 1e-12))
        offsets = np.cumsum([0] + [len(ch.links) for ch in self.chains])
        touched = np.zeros((g, offsets[-1]), dtype=bool)
        on_table = np.zeros(g, dtype=bool)
        reach = np.ones((g, offsets[-1]), dtype=bool) if reach is None else np.asarray(reach, dtype=bool)
        iterations = np.zeros(g, dtype=int)
        # Last conservative state of a finger whose last step was a guess: (q of its joints, distances).
        saved: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        for _ in range(self.max_iter):
            live = np.flatnonzero(np.any([a.any(axis=1) for a in active], axis=0)) if active else np.array([], int)
            if live.size == 0:
                break
            iterations[live] += 1
            frames = fk(self.hand, q[live])
            for r, c in enumerate(live):
                collider.set_pose(object_poses[c])
                for f, ch in enumerate(self.chains):
                    if active[f][c].any():
                        self._advance(c, f, ch, r, frames, q, active, touched, offsets, saved, collider,
                                      reach[c, offsets[f]:offsets[f + 1]],
                                      None if tables is None else tables[c], on_table)
        return ClosingResult(q, iterations, touched, on_table)

    def _plan(self, f: int, ch: Chain, act: np.ndarray) -> _StepPlan:
        key = (f, act.tobytes())
        plan = self._plans.get(key)
        if plan is None:
            links = np.flatnonzero(ch.moves[:, act].any(axis=1))
            bounds = np.maximum(ch.lever[links][:, act] @ np.abs(ch.rates[act]), 1e-12)
            plan = self._plans[key] = _StepPlan(
                np.flatnonzero(act).tolist(), ch.q_index[act].tolist(), ch.rates[act].tolist(),
                ch.lower[act].tolist(), ch.upper[act].tolist(), links.tolist(), bounds.tolist(),
                [np.flatnonzero(act & ch.moves[k]).tolist() for k in range(len(ch.links))])
        return plan

    def _advance(self, c, f, ch, r, frames, q, active, touched, offsets, saved, collider, reach,
                 table=None, on_table=None) -> None:
        """One round for finger ``f`` of candidate ``c``: measure (the links in ``reach``),
        detect touches (``on_table[c]`` set when the table stops a link), step. Scalar
        Python on purpose: a finger has two or three joints and links, where numpy's
        per-call cost would dominate."""
        act = active[f][c]
        plan = now = self._plan(f, ch, act)
        n_l = len(ch.links)
        dist = np.full(n_l, np.inf)
        normal_speed = np.zeros(n_l)  # speed of each link's nearest point toward the object
        for k in plan.links:
            geo = self.geometry.get(ch.links[k])
            if geo is None:
                continue
            F = frames[ch.links[k]][r]
            table_h = math.inf
            near = []  # (point, inward normal) of each surface within tol: what the touch is against
            if table is not None:
                # the table: the lowest hull vertex's height; a guess that went under it is undone
                V = geo.vertices @ F[:3, :3].T + F[:3, 3]
                h = V @ table[:3] + table[3]
                low = int(np.argmin(h))
                if h[low] < 0.0 and (c, f) in saved:
                    q[c, ch.q_index], dist = saved.pop((c, f))
                    self._step(c, f, ch, q, act, dist, None, active)
                    return
                dist[k] = table_h = max(float(h[low]), 0.0)
                normal_speed[k] = -float(table[:3] @ self._point_velocity(ch, now.movers[k], V[low], frames, r))
                if table_h <= self.tol:
                    near.append((V[low], -np.asarray(table[:3], dtype=float)))
            if not reach[k]:
                if dist[k] <= self.tol:
                    touched[c, offsets[f] + k] = True
                    on_table[c] = True
                    act, now = self._touch(ch, f, k, act, near, frames, r, normal_speed)
                continue
            geo.set_transform(F)
            prox = collider.distance(geo, coarse=True)
            if prox.colliding:
                key = (c, f)
                if key in saved:
                    # The last step was a guess and went too far: back to the last
                    # conservative state and take the safe step from there.
                    q[c, ch.q_index], dist = saved.pop(key)
                    self._step(c, f, ch, q, act, dist, None, active)
                    return
                dist[k] = 0.0  # cannot happen from a conservative state; stop the link here
            elif prox.distance < dist[k]:
                dist[k] = prox.distance
                if prox.distance > 0 and np.all(np.isfinite(prox.link_point)):
                    n = (prox.point - prox.link_point) / prox.distance
                    normal_speed[k] = n @ self._point_velocity(ch, now.movers[k], prox.link_point, frames, r)
                    if prox.distance <= self.tol:
                        near.insert(0, (prox.link_point, n))
            elif prox.distance <= self.tol and prox.distance > 0 and np.all(np.isfinite(prox.link_point)):
                # the table is nearer, the object within tol too: both resist
                near.append((prox.link_point, (prox.point - prox.link_point) / prox.distance))
            if dist[k] <= self.tol:
                touched[c, offsets[f] + k] = True
                if table_h <= self.tol:
                    on_table[c] = True
                # a touch with no measured normal (a sliver of overlap) stops every joint moving the link
                act, now = self._touch(ch, f, k, act, near or None, frames, r, normal_speed)
        saved.pop((c, f), None)
        if act.any():
            self._step(c, f, ch, q, act, dist, normal_speed, active, saved)
        else:
            active[f][c] = act

    def _point_velocity(self, ch: Chain, joints: list, p: np.ndarray, frames, r: int) -> np.ndarray:
        """Velocity (3,) of point ``p`` (palm frame), fixed on a link moved by the chain's
        ``joints``, per unit closing parameter."""
        v = np.zeros(3)
        for i in joints:
            F = frames[ch.child[i]][r]
            a = F[:3, :3] @ ch.axis[i]
            if ch.prismatic[i]:
                v += ch.rates[i] * a
            else:
                d = p - F[:3, 3]  # a x d, written out: np.cross costs ten times more here
                v += ch.rates[i] * np.array([a[1] * d[2] - a[2] * d[1], a[2] * d[0] - a[0] * d[2],
                                             a[0] * d[1] - a[1] * d[0]])
        return v

    def _step(self, c, f, ch, q, act, dist, normal_speed, active, saved=None) -> None:
        """Advance the finger's active joints: conservatively, or by a guess toward contact."""
        plan = self._plan(f, ch, act)
        half = 0.5 * self.tol
        safe = guess = math.inf
        moving = False
        for k, bound in zip(plan.links, plan.bounds):
            d = float(dist[k])
            if not math.isfinite(d):
                continue
            moving = True
            # aim tol/2 short of the bound: a prismatic pad's bound is exact, and landing at
            # exactly zero distance reads as a collision
            safe = min(safe, max(d - half, 0.0) / bound)
            if normal_speed is not None:
                # Newton-like guess: where the nearest point, moving at its current normal
                # speed, would be tol/2 away; never more than GUARD of motion past the
                # conservative bound, so a link cannot jump through a thin wall.
                vn = float(normal_speed[k])
                guess = min(guess, (d - half) / vn if vn > 1e-9 else math.inf, (d + GUARD) / bound)
        step = math.inf
        if moving:
            step = safe if normal_speed is None else max(safe, guess)
        qs = [float(q[c, j]) for j in plan.columns]
        room = [(hi - qi) / rate if rate > 0 else (lo - qi) / rate
                for qi, rate, lo, hi in zip(qs, plan.rates, plan.lower, plan.upper)]
        hit = []
        if step >= min(room):
            step = min(room)
            hit = [i for i, rm in zip(plan.joints, room) if rm <= step + 1e-12]
        guessed = saved is not None and moving and step > safe * (1 + 1e-9)
        if guessed:
            saved[(c, f)] = (q[c, ch.q_index].copy(), dist.copy())
        for j, qi, rate, lo, hi in zip(plan.columns, qs, plan.rates, plan.lower, plan.upper):
            q[c, j] = min(max(qi + rate * step, lo), hi)
        if not guessed:
            # A guessed step must be measured once more before its joints may stop at a
            # limit; the next round finds no room and stops them then.
            act = act.copy()
            act[hit] = False
            active[f][c] = act


def make_strategy(hand, geometry: dict[str, LinkGeometry], **kwargs) -> ClosingStrategy:
    """The kinematic closing of ``hand``, following the rule its sidecar names (``closing.strategy``).

    Raises
    ------
    graspqm.errors.InputError
        For a name with no rule, or joints that cannot carry it out.
    """
    return ClosingStrategy(hand, geometry, **kwargs)
