"""The seven grasp quality metrics of the paper, plus Ferrari-Canny epsilon and force closure.

Every function takes arrays over grasps, ``(g, ...)``, and works in numpy batches;
the only per-grasp Python is the qhull call behind Q_C2 and epsilon. Definitions
follow ``docs/metrics.md``; the conventions where the paper is silent are in
``docs/metrics.md``.

Names: ``p`` contact points, ``n`` unit inward normals, ``c`` centre of mass,
``rho`` characteristic length, ``r = (p - c) / rho``, ``R = [t1 t2 n]`` contact
frames, ``m`` friction-cone edges, ``mu`` friction coefficient.
"""

from __future__ import annotations

import logging
import time

import numpy as np
import pandas as pd
from scipy.spatial import ConvexHull, QhullError

from .errors import InputError
from .kinematics import point_jacobian
from .planning.families import FAMILIES

log = logging.getLogger(__name__)

#: The paper's seven metrics, in its order: one name for the concept everywhere.
SEVEN: tuple[str, ...] = ("Q_A1", "Q_B1", "Q_B2", "Q_B3", "Q_C2", "Q_D1", "Q_D2")
#: Extras computed beside them (never part of the seven).
EXTRA_METRICS: tuple[str, ...] = ("epsilon", "force_closure")
#: Degenerate-case labels, most basic first; a grasp carries the first that applies.
DEGENERATE: tuple[str, ...] = (
    "too_few_contacts", "two_contacts", "coincident", "collinear", "flat_hull", "rank_deficient")

# Relative tolerances. Geometry is compared with rho (contacts closer than 1e-9 rho
# coincide); singular values with the largest one (numerical rank); a projection
# shorter than 1e-6 of its vector is "parallel to the normal".
_GEOM_TOL = 1e-9
_RANK_TOL = 1e-9
_PROJ_TOL = 1e-6
# The origin is "strictly inside" W when it is deeper than this below every facet
# (wrench units: normal force 1, torque / rho).
_INSIDE_TOL = 1e-9
# qhull options tried in order. "Q0" (no pre-merging) is about 3x faster than the
# 6-D default "Qx" and agrees with it to ~1e-14 whenever it succeeds. It reports a
# precision error on some inputs (contacts sharing a normal: identical force
# circles); "QJ" (joggle; qhull's fixed seed, so deterministic) then costs about
# half of "Qx" there and agrees with it to ~1e-8 (volume) and ~1e-10 (epsilon).
_QHULL_TRIES = ("Q0", "QJ", None)


# --------------------------------------------------------------------------- frames


def contact_frames(normals: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
    """Right-handed contact frames ``R = [t1 t2 n]`` (columns).

    Parameters
    ----------
    normals : (..., 3) float
        Inward contact normals (normalised here).
    reference : (..., 3) float, optional
        A direction per contact; ``t1`` is its projection on the tangent plane when
        that projection is not negligible (sine of the angle to ``n`` above 1e-6).
        Elsewhere, and when omitted, ``t1`` is the projection of the coordinate axis
        least aligned with ``n`` (lowest index on ties): deterministic, but not
        rotation-equivariant.

    Returns
    -------
    (..., 3, 3) float
        ``R[..., :, 0] = t1``, ``R[..., :, 1] = t2 = n x t1``, ``R[..., :, 2] = n``;
        ``t1 x t2 = n`` and ``det R = +1``.
    """
    n = np.asarray(normals, dtype=float)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    axis = np.eye(3)[np.argmin(np.abs(n), axis=-1)]
    t = axis - np.sum(axis * n, axis=-1, keepdims=True) * n
    if reference is not None:
        ref = np.broadcast_to(np.asarray(reference, dtype=float), n.shape)
        tr = ref - np.sum(ref * n, axis=-1, keepdims=True) * n
        usable = np.linalg.norm(tr, axis=-1) > _PROJ_TOL * np.linalg.norm(ref, axis=-1)
        t = np.where(usable[..., None], tr, t)
    t1 = t / np.linalg.norm(t, axis=-1, keepdims=True)
    t2 = np.cross(n, t1)
    return np.stack([t1, t2, n], axis=-1)


def _cross_matrix(v: np.ndarray) -> np.ndarray:
    """``[v]x`` for every vector: (..., 3) -> (..., 3, 3)."""
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], axis=-2
    )


def grasp_matrix(
    points: np.ndarray,
    normals: np.ndarray,
    com: np.ndarray,
    rho: float | np.ndarray,
    soft_finger: bool = False,
    frames: np.ndarray | None = None,
) -> np.ndarray:
    """Grasp matrix of point contacts with friction (optionally soft fingers).

    Parameters
    ----------
    points, normals : (g, n, 3) float
        Contacts (all valid: no padding here) and inward normals.
    com : (3,) or (g, 3) float
    rho : float or (g,) float
    soft_finger : bool
        Add a torsional column ``[0; n_i]`` per contact (the torsional moment in
        units of rho, so that the matrix stays scale-free; see docs/metrics.md).
    frames : (g, n, 3, 3) float, optional
        Contact frames; ``contact_frames(normals)`` when omitted.

    Returns
    -------
    (g, 6, 3n) float, or (g, 6, 4n) with soft fingers
        Block i = ``[R_i ; [r_i]x R_i]`` with ``r_i = (p_i - c) / rho``.
    """
    p = np.asarray(points, dtype=float)
    g, nc = p.shape[:2]
    R = contact_frames(normals) if frames is None else np.asarray(frames, dtype=float)
    c = np.broadcast_to(np.asarray(com, dtype=float), (g, 3))
    rh = np.broadcast_to(np.asarray(rho, dtype=float), (g,))
    r = (p - c[:, None, :]) / rh[:, None, None]
    top = R  # (g, n, 3, 3)
    bottom = _cross_matrix(r) @ R
    blocks = np.concatenate([top, bottom], axis=-2)  # (g, n, 6, 3)
    if soft_finger:
        tors = np.concatenate([np.zeros((g, nc, 3)), R[..., :, 2]], axis=-1)[..., None]
        blocks = np.concatenate([blocks, tors], axis=-1)  # (g, n, 6, 4)
    return blocks.transpose(0, 2, 1, 3).reshape(g, 6, -1)


# ------------------------------------------------------------------ polygon metrics


def _polygon_metrics(p: np.ndarray, rho: np.ndarray):
    """Q_B2, Q_B3 and polygon facts for a dense batch of ``n >= 3`` contacts.

    Parameters
    ----------
    p : (k, n, 3) float
    rho : (k,) float

    Returns
    -------
    q_b2, q_b3 : (k,) float
    plane_normal : (k, 3) float (meaningful where not collinear)
    collinear, coincident : (k,) bool
    """
    k, n = p.shape[:2]
    q = p - p.mean(axis=1, keepdims=True)
    _, s, vt = np.linalg.svd(q, full_matrices=False)
    collinear = s[:, 1] <= _GEOM_TOL * rho
    diff = p[:, :, None, :] - p[:, None, :, :]
    dist = np.where(np.eye(n, dtype=bool), np.inf, np.linalg.norm(diff, axis=-1))
    close = dist <= _GEOM_TOL * rho[:, None, None]
    coincident = close.any(axis=(1, 2))
    # a contact within tolerance of an earlier one is a repeat: the hull is of the distinct points
    repeat = np.triu(close, k=1).any(axis=1)  # (k, n): j repeats some i < j
    # 2-D coordinates in the best-fit plane, origin at the centroid (inside the hull).
    xy = np.einsum("knj,kaj->kna", q, vt[:, :2, :])
    order = np.argsort(np.arctan2(xy[..., 1], xy[..., 0]), axis=1, kind="stable")
    v = np.take_along_axis(xy, order[..., None], axis=1)  # counter-clockwise in (u1, u2)

    area = _convex_area_star(v, rho, ~np.take_along_axis(repeat, order, axis=1))
    area_max = 0.5 * n * rho**2 * np.sin(2.0 * np.pi / n)
    q_b2 = np.clip(area / area_max, 0.0, 1.0)

    e_in = v - np.roll(v, 1, axis=1)  # edge arriving at vertex i
    e_out = np.roll(v, -1, axis=1) - v  # edge leaving vertex i
    turn = np.arctan2(_cross2(e_in, e_out), np.sum(e_in * e_out, axis=-1))
    theta = 180.0 - np.degrees(turn)  # inner angles, sum (n - 2) 180 for a simple polygon
    theta_bar = 180.0 * (n - 2) / n
    theta_max = (n - 2) * (180.0 - theta_bar) + 2.0 * theta_bar
    q_b3 = np.clip(1.0 - np.abs(theta - theta_bar).sum(axis=1) / theta_max, 0.0, 1.0)

    bad = collinear | coincident
    q_b2 = np.where(collinear, 0.0, q_b2)
    q_b3 = np.where(bad, 0.0, q_b3)
    return q_b2, q_b3, vt[:, 2, :], collinear, coincident


def _cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _convex_area_star(v: np.ndarray, rho: np.ndarray, keep: np.ndarray | None = None) -> np.ndarray:
    """Area of the convex hull of points sorted by angle around an interior point.

    ``keep`` (k, n) bool: the points to use (default all); a repeated point must be left
    out, as a pair of equal points would both look straight and be dropped together.

    Vertices that are reflex (or straight) with respect to their active neighbours lie
    inside the triangle (centre, previous, next), so they are dropped all at once;
    repeating until none is left leaves exactly the hull vertices (a vectorised
    Graham scan). ``v`` : (k, n, 2), counter-clockwise, relative to the interior point.
    """
    k, n = v.shape[:2]
    active = np.ones((k, n), dtype=bool) if keep is None else keep.copy()
    active &= (active.sum(axis=1) >= 3)[:, None]
    idx = np.arange(n)
    back = (idx[:, None] - np.arange(1, n)[None, :]) % n  # (n, n-1): i-1, i-2, ...
    fwd = (idx[:, None] + np.arange(1, n)[None, :]) % n
    rows = np.arange(k)[:, None]
    tol = (_GEOM_TOL * rho) ** 2
    for _ in range(n):
        prev = back[idx, np.argmax(active[:, back], axis=2)]  # (k, n)
        nxt = fwd[idx, np.argmax(active[:, fwd], axis=2)]
        vp, vn = v[rows, prev], v[rows, nxt]
        turn = _cross2(v - vp, vn - v)
        drop = active & (turn <= tol[:, None])
        if not drop.any():
            break
        active &= ~drop
        # fewer than three vertices left: no area (collinear input).
        active &= (active.sum(axis=1) >= 3)[:, None]
    nxt = fwd[idx, np.argmax(active[:, fwd], axis=2)]
    shoelace = _cross2(v, v[rows, nxt])
    return 0.5 * np.where(active, shoelace, 0.0).sum(axis=1)


# --------------------------------------------------------------------- wrench space


def _wrench_points(r: np.ndarray, R: np.ndarray, mu: float, m: int) -> np.ndarray:
    """Cone-edge wrenches of every contact: (k, n, 3), (k, n, 3, 3) -> (k, n*m, 6)."""
    a = 2.0 * np.pi * np.arange(m) / m
    dirs = np.stack([mu * np.cos(a), mu * np.sin(a), np.ones(m)], axis=-1)  # (m, 3), frame coords
    f = np.einsum("knij,mj->knmi", R, dirs)  # n_i + mu (cos a t1 + sin a t2)
    tau = np.cross(r[:, :, None, :], f)
    k = r.shape[0]
    return np.concatenate([f, tau], axis=-1).reshape(k, -1, 6)


def _hull_metrics(w: np.ndarray):
    """Volume, epsilon and flatness of the convex hulls of wrench sets (k, N, 6).

    Returns volume (k,), epsilon (k,), flat (k,) bool and the (wall, CPU) seconds
    spent in qhull.
    """
    k = w.shape[0]
    vol = np.zeros(k)
    eps = np.zeros(k)
    # Affine rank below 6 is known without qhull: skip the call (and its exception).
    s = np.linalg.svd(w - w.mean(axis=1, keepdims=True), compute_uv=False)
    flat = s[:, -1] <= _RANK_TOL * s[:, 0]
    t0, c0 = time.perf_counter(), time.process_time()
    for j in np.flatnonzero(~flat):
        hull = None
        for opts in _QHULL_TRIES:
            try:
                hull = ConvexHull(w[j], qhull_options=opts)
                break
            except QhullError:
                continue
        if hull is None or not np.isfinite(hull.volume):
            flat[j] = True
            continue
        vol[j] = hull.volume
        # Facet planes n.x + b <= 0 inside, |n| = 1: the origin's distance to a plane
        # is -b, so it is strictly inside iff max(b) < 0 and epsilon = -max(b).
        depth = -hull.equations[:, -1].max()
        eps[j] = depth if depth > _INSIDE_TOL else 0.0
    return vol, eps, flat, (time.perf_counter() - t0, time.process_time() - c0)


# ----------------------------------------------------------------- joint metrics


def posture_metric(joint_values: np.ndarray, joint_limits: np.ndarray) -> np.ndarray:
    """Q_D1 = 1 - mean_i ((y_i - a_i) / (a_i - y_iM))^2 over joints with a range.

    Parameters
    ----------
    joint_values : (g, n_q) float, radians (or metres for prismatic joints)
    joint_limits : (n_q, 2) float, (lower, upper)

    Returns
    -------
    (g,) float in [0, 1]: 1 with every joint at mid-range, 0 with every joint at a limit.
    A joint beyond its limit counts as at the limit; zero-range joints are skipped;
    with no joint left the value is 1.
    """
    y = np.atleast_2d(np.asarray(joint_values, dtype=float))
    lim = np.asarray(joint_limits, dtype=float)
    mid = lim.mean(axis=1)
    half = 0.5 * (lim[:, 1] - lim[:, 0])  # |a_i - y_iM| whichever limit is nearer
    ranged = half > 0
    if not ranged.any():
        return np.ones(y.shape[0])
    term = np.minimum(((y[:, ranged] - mid[ranged]) / half[ranged]) ** 2, 1.0)
    return 1.0 - term.mean(axis=1)


# ---------------------------------------------------------------------- main entry


def _as_batch(name, value, shape_tail, g):
    a = np.asarray(value, dtype=float)
    if a.shape == shape_tail:
        a = np.broadcast_to(a, (g, *shape_tail))
    if a.shape != (g, *shape_tail):
        raise InputError(None, f"expected shape {shape_tail} or {(g, *shape_tail)}, got {a.shape}", key=name)
    return a


def _checked_inputs(points, normals, com, rho, n_contacts, joint_values, joint_limits, contact_jacobians,
                    mu, cone_edges):
    """Arrays of compute_metrics' arguments, or InputError naming the bad one."""
    p = np.asarray(points, dtype=float)
    nrm = np.asarray(normals, dtype=float)
    if p.ndim != 3 or p.shape[-1] != 3:
        raise InputError(None, f"expected shape (g, n_max, 3), got {p.shape}", key="points")
    if nrm.shape != p.shape:
        raise InputError(None, f"expected shape {p.shape} like points, got {nrm.shape}", key="normals")
    g, n_max = p.shape[:2]
    c = _as_batch("com", com, (3,), g)
    rh = np.asarray(rho, dtype=float)
    rh = np.broadcast_to(rh, (g,)) if rh.ndim == 0 else rh
    if rh.shape != (g,) or not np.all(np.isfinite(rh) & (rh > 0)):
        raise InputError(None, "expected a positive finite float or (g,) array", key="rho")
    if n_contacts is None:
        nc = np.full(g, n_max, dtype=int)
    else:
        nc = np.asarray(n_contacts)
        if nc.shape != (g,) or not np.issubdtype(nc.dtype, np.integer) or np.any((nc < 0) | (nc > n_max)):
            raise InputError(None, f"expected (g,) integers in [0, {n_max}]", key="n_contacts")
    if not (np.isfinite(mu) and mu >= 0):
        raise InputError(None, f"expected a finite friction coefficient >= 0, got {mu}", key="mu")
    if int(cone_edges) != cone_edges or cone_edges < 3:
        raise InputError(None, f"expected an integer >= 3, got {cone_edges}", key="cone_edges")
    valid = np.arange(n_max)[None, :] < nc[:, None]
    if not (np.all(np.isfinite(p[valid])) and np.all(np.isfinite(nrm[valid]))):
        raise InputError(None, "non-finite value in a valid contact row", key="points/normals")
    if np.any(np.linalg.norm(nrm[valid], axis=-1) < 1e-12):
        raise InputError(None, "zero-length normal in a valid contact row", key="normals")
    jac = None
    if contact_jacobians is not None:
        jac = np.asarray(contact_jacobians, dtype=float)
        if jac.ndim != 4 or jac.shape[:3] != (g, n_max, 3):
            raise InputError(None, f"expected shape (g, n_max, 3, n_a) = ({g}, {n_max}, 3, n_a), got {jac.shape}",
                             key="contact_jacobians")
    y = lim = None
    if joint_values is not None:
        if joint_limits is None:
            raise InputError(None, "joint_values given without joint_limits", key="joint_limits")
        y = np.asarray(joint_values, dtype=float)
        lim = np.asarray(joint_limits, dtype=float)
        if y.ndim != 2 or y.shape[0] != g:
            raise InputError(None, f"expected shape (g, n_q) with g = {g}, got {y.shape}", key="joint_values")
        if lim.shape != (y.shape[1], 2) or np.any(lim[:, 1] < lim[:, 0]):
            raise InputError(None, f"expected ({y.shape[1]}, 2) with lower <= upper, got {lim.shape}",
                             key="joint_limits")
    return p, nrm, c, rh, nc, y, lim, jac


def _group_metrics(p, nrm, c, rh, jac, mu, m, soft_finger):
    """Contact metrics of ``k`` grasps with the same ``n >= 2`` contacts.

    p, nrm : (k, n, 3); c : (k, 3); rh : (k,); jac : (k, n, 3, n_a) or None.
    Returns a dict of (k,) arrays, the (k,) labels and the qhull (wall, CPU) seconds.
    """
    k, n = p.shape[:2]
    nrm = nrm / np.linalg.norm(nrm, axis=-1, keepdims=True)
    r = (p - c[:, None, :]) / rh[:, None, None]
    res = {name: np.zeros(k) for name in ["Q_A1", "Q_B2", "Q_B3", "Q_C2", "Q_D2", "epsilon"]}
    lab = np.full(k, "", dtype=object)

    # Tangent reference, rotation-equivariant and order-free: the normal of the
    # contacts' best-fit plane (a line: with m even its sign does not matter),
    # else the direction to the centre of mass, else a coordinate axis.
    ref = -r
    if n >= 3:
        res["Q_B2"], res["Q_B3"], plane_n, collinear, coincident = _polygon_metrics(p, rh)
        pn = np.broadcast_to(plane_n[:, None, :], nrm.shape)
        proj = pn - np.sum(pn * nrm, axis=-1, keepdims=True) * nrm
        use = (~collinear)[:, None] & (np.linalg.norm(proj, axis=-1) > _PROJ_TOL)
        ref = np.where(use[..., None], pn, ref)
        lab[collinear] = "collinear"
        lab[coincident] = "coincident"
    else:
        lab[:] = "two_contacts"
    R = contact_frames(nrm, reference=ref)

    G = grasp_matrix(p, nrm, c, rh, frames=R)
    _, sg, vt = np.linalg.svd(G, full_matrices=False)
    s_a1 = np.linalg.svd(grasp_matrix(p, nrm, c, rh, True, R), compute_uv=False) if soft_finger else sg
    if s_a1.shape[1] == 6:
        full_rank = s_a1[:, -1] > _RANK_TOL * s_a1[:, 0]
        res["Q_A1"] = np.where(full_rank, s_a1[:, -1], 0.0)
    else:  # 3n < 6
        full_rank = np.zeros(k, dtype=bool)
    rank_def = ~full_rank

    if jac is not None:
        jh = np.einsum("knji,knja->knia", R, jac).reshape(k, 3 * n, -1)
        # H = (G+)^T J_h = U S^-1 V^T J_h; U is orthogonal, so H's singular values
        # are those of S^-1 V^T J_h (S^-1 with the pseudo-inverse's cut-off).
        inv = np.where(sg > _RANK_TOL * sg[:, :1], 1.0 / np.where(sg > 0, sg, 1.0), 0.0)
        sh = np.linalg.svd(inv[:, :, None] * (vt @ jh), compute_uv=False)
        ok = (sh[:, 0] > 0) & (sh[:, -1] > _RANK_TOL * sh[:, 0])
        res["Q_D2"] = np.where(ok, sh[:, -1] / np.where(ok, sh[:, 0], 1.0), 0.0)
        rank_def |= ~ok

    times = (0.0, 0.0)
    if n >= 3:  # two contacts span at most 5 affine dimensions of wrench space
        res["Q_C2"], res["epsilon"], flat, times = _hull_metrics(_wrench_points(r, R, mu, m))
        lab[(lab == "") & flat] = "flat_hull"
    lab[(lab == "") & rank_def] = "rank_deficient"
    return res, lab, times


def compute_metrics(
    points: np.ndarray,
    normals: np.ndarray,
    com: np.ndarray,
    rho: float | np.ndarray,
    *,
    n_contacts: np.ndarray | None = None,
    joint_values: np.ndarray | None = None,
    joint_limits: np.ndarray | None = None,
    contact_jacobians: np.ndarray | None = None,
    mu: float = 0.5,
    cone_edges: int = 8,
    soft_finger: bool = False,
) -> pd.DataFrame:
    """The seven metrics, epsilon and force closure of a batch of grasps.

    Parameters
    ----------
    points, normals : (g, n_max, 3) float
        Contacts in the object frame, inward normals; rows beyond ``n_contacts[i]``
        are padding and ignored (may be NaN).
    com : (3,) or (g, 3) float
        Centre of mass.
    rho : float or (g,) float
        Characteristic length (> 0).
    n_contacts : (g,) int, optional
        Valid contacts per grasp; all ``n_max`` when omitted.
    joint_values : (g, n_q) float, optional
        Final joint values of every joint of the hand (coupled joints each), for Q_D1.
    joint_limits : (n_q, 2) float, optional
        Their (lower, upper) limits.
    contact_jacobians : (g, n_max, 3, n_a) float, optional
        Velocity of each contact point per actuated degree of freedom, object frame;
        rotated here into each contact frame and stacked into ``J_h`` (3n, n_a).
    mu : float
        Friction coefficient of the linearised cones.
    cone_edges : int
        Cone edges ``m`` (keep it even: see docs/metrics.md on tangents).
    soft_finger : bool
        Soft-finger grasp matrix for Q_A1 (Q_D2 and the wrench space stay point contacts).

    Returns
    -------
    pandas.DataFrame, one row per grasp, input order
        ``Q_A1 Q_B1 Q_B2 Q_B3 Q_C2 Q_D1 Q_D2`` (float), ``epsilon`` (float),
        ``force_closure`` (bool), ``degenerate`` (str, "" when fine, else one of
        ``DEGENERATE``). Every value is finite, except Q_D1 / Q_D2 which are NaN
        when their inputs (joints, Jacobians) are not given.
        ``df.attrs["degenerate_counts"]`` counts each label; ``df.attrs["timings"]``
        holds the wall and CPU seconds in qhull and in total.
    """
    t_start, c_start = time.perf_counter(), time.process_time()
    p, nrm, c, rh, nc, y, lim, jac = _checked_inputs(
        points, normals, com, rho, n_contacts, joint_values, joint_limits, contact_jacobians, mu, cone_edges)
    g = p.shape[0]
    out = {name: np.zeros(g) for name in ["Q_A1", "Q_B1", "Q_B2", "Q_B3", "Q_C2", "Q_D2", "epsilon"]}
    label = np.full(g, "", dtype=object)
    hull_s = hull_cpu = 0.0

    for n in np.unique(nc):  # one dense batch per contact count
        idx = np.flatnonzero(nc == n)
        if n < 2:
            label[idx] = "too_few_contacts"
            if n == 1:
                out["Q_B1"][idx] = np.clip(1.0 - np.linalg.norm(p[idx, 0] - c[idx], axis=-1) / rh[idx], 0.0, 1.0)
            continue
        pg = p[idx, :n]
        out["Q_B1"][idx] = np.clip(1.0 - np.linalg.norm(pg.mean(axis=1) - c[idx], axis=-1) / rh[idx], 0.0, 1.0)
        res, label[idx], (dt, dc) = _group_metrics(
            pg, nrm[idx, :n], c[idx], rh[idx], None if jac is None else jac[idx, :n], mu, int(cone_edges),
            soft_finger)
        for name, values in res.items():
            out[name][idx] = values
        hull_s += dt
        hull_cpu += dc

    if jac is None:
        out["Q_D2"][:] = np.nan
    df = pd.DataFrame(
        {
            "Q_A1": out["Q_A1"], "Q_B1": out["Q_B1"], "Q_B2": out["Q_B2"], "Q_B3": out["Q_B3"],
            "Q_C2": out["Q_C2"], "Q_D1": np.full(g, np.nan) if y is None else posture_metric(y, lim),
            "Q_D2": out["Q_D2"], "epsilon": out["epsilon"], "force_closure": out["epsilon"] > 0,
            "degenerate": pd.Series(label, dtype=object).astype(str),
        }
    )
    counts = degenerate_counts(df)
    df.attrs["degenerate_counts"] = counts
    df.attrs["timings"] = {"qhull_s": hull_s, "total_s": time.perf_counter() - t_start,
                           "qhull_cpu_s": hull_cpu, "total_cpu_s": time.process_time() - c_start}
    if counts:
        log.info("metrics of %d grasps: degenerate cases %s", g, counts)
    return df


def degenerate_counts(metrics: pd.DataFrame) -> dict[str, int]:
    """Number of grasps per degenerate label, in ``DEGENERATE`` order (absent labels omitted)."""
    vc = metrics["degenerate"].value_counts()
    return {name: int(vc[name]) for name in DEGENERATE if name in vc.index}


# --------------------------------------------------------------------------- the metrics stage


def contact_arrays(candidates: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[list[str]]]:
    """Padded contact arrays from a candidates table's list columns.

    Returns
    -------
    points, normals : (g, n_max, 3) float
        Object frame; padding rows are NaN.
    n_contacts : (g,) int
    links : list of g lists of link names
    """
    n = candidates["n_contacts"].to_numpy(dtype=int)
    g, n_max = len(candidates), max(int(n.max(initial=0)), 1)
    points = np.full((g, n_max, 3), np.nan)
    normals = np.full((g, n_max, 3), np.nan)
    for i, (p, nr, k) in enumerate(zip(candidates["contact_points"], candidates["contact_normals"], n)):
        points[i, :k] = np.asarray(p, dtype=float).reshape(k, 3)
        normals[i, :k] = np.asarray(nr, dtype=float).reshape(k, 3)
    links = [list(x) for x in candidates["contact_links"]]
    return points, normals, n, links


def contact_jacobians(hand, candidates: pd.DataFrame, points: np.ndarray, links: list[list[str]]) -> np.ndarray:
    """Velocity of every contact point per actuated DOF, in the object frame.

    The contact is taken as fixed on its link at the final configuration ``q_final``;
    couplings are folded in by :func:`graspqm.kinematics.point_jacobian`.

    Returns
    -------
    (g, n_max, 3, n_a) float; padding rows are zero.
    """
    from scipy.spatial.transform import Rotation

    g, n_max = points.shape[:2]
    R_op = Rotation.from_quat(candidates[["qx", "qy", "qz", "qw"]].to_numpy(float)).as_matrix()  # palm -> object
    t_op = candidates[["px", "py", "pz"]].to_numpy(float)
    q = np.stack([np.asarray(v, dtype=float) for v in candidates["q_final"]]) if g else np.zeros((0, hand.C.shape[0]))
    p_palm = np.einsum("gji,gnj->gni", R_op, np.nan_to_num(points) - t_op[:, None, :])  # R^T (p - t)
    J = np.zeros((g, n_max, 3, hand.C.shape[1]))
    pairs: dict[str, list[tuple[int, int]]] = {}
    for i, ls in enumerate(links):
        for j, link in enumerate(ls):
            pairs.setdefault(link, []).append((i, j))
    for link, ij in pairs.items():  # one batched call per link
        gi, sj = np.array(ij).T
        Jp = point_jacobian(hand, q[gi], link, p_palm[gi, sj])  # (k, 3, n_a), palm frame
        J[gi, sj] = np.einsum("kab,kbd->kad", R_op[gi], Jp)
    return J


def candidate_metrics(candidates: pd.DataFrame, properties, hand, *, mu=0.5, cone_edges=8, soft_finger=False) -> pd.DataFrame:
    """The metrics table of a candidates table: ``grasp_id``, the seven, extras, ``n_contacts``.

    Everything is recomputed from the stored contacts, the final joint values and the
    object's ``com`` and ``rho``, so the table is reproducible from ``candidates.parquet``.
    """
    points, normals, n, links = contact_arrays(candidates)
    if len(candidates) == 0:
        cols = ["grasp_id", *SEVEN, *EXTRA_METRICS, "degenerate", "n_contacts"]
        return pd.DataFrame({c: pd.Series(dtype=object if c in ("grasp_id", "degenerate") else float) for c in cols})
    q = np.stack([np.asarray(v, dtype=float) for v in candidates["q_final"]])
    df = compute_metrics(
        points,
        normals,
        np.asarray(properties.com, dtype=float),
        float(properties.rho),
        n_contacts=n,
        joint_values=q,
        joint_limits=hand.limits,
        contact_jacobians=contact_jacobians(hand, candidates, points, links),
        mu=mu,
        cone_edges=cone_edges,
        soft_finger=soft_finger,
    )
    counts = df.attrs.get("degenerate_counts", {})
    df.insert(0, "grasp_id", candidates["grasp_id"].to_numpy())
    df["n_contacts"] = n
    # the grasp family (docs/candidates.md), one-hot for the beyond-the-paper models; never one of the seven
    family = candidates["family"].astype(str).to_numpy() if "family" in candidates else np.full(len(df), "precision")
    df["family"] = family
    for f in FAMILIES:
        df[f"family_{f}"] = (family == f).astype(np.int64)
    df.attrs["degenerate_counts"] = counts
    return df
