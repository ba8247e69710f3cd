"""Grasp families: how each attempt's approach line, roll, preshape and stopping rule are drawn.

Three families, each one sampler behind the same interface (``draw_<family>(rng, ctx, n) -> Draw``),
mixed per hand by their shares (sidecar ``families``, config ``candidates.families``); the planner in
:mod:`graspqm.planning.candidates` treats every draw the same way afterwards (approach, closing, contacts,
feasibility). docs/candidates.md, "Grasp families", describes them:

- ``power``: the line aims at the centre of mass, the hand opens wide (the sidecar's
  ``families.power.open_deg``) with its opposition axis across the object's narrowest width seen along the
  approach, and moves in until the first touch with no back-off; it is kept only when the palm side is
  in contact after closing and the fingers wrap the object (enough of them touch, two from opposite
  sides: :func:`wrap_opposition_deg`).
- ``precision``: today's fingertip grasps: lines through surface samples (against the normal) or
  through the centre of mass from a sphere of directions, backed off ``[backoff_min, backoff_max]``
  after the first touch so the palm stays clear.
- ``antipodal``: a contact pair on the surface whose connecting line lies inside both friction cones
  (the pair test of Dex-Net 2.0, Mahler et al. 2017); the hand's two opposed fingers are put on the
  pair's axis, the approach drawn among the rolls about it, and the palm stops where the fingertip
  pads reach the pair (or at an earlier touch, kept when within ``pair_depth_tol``).

Every family draws its approach directions in the table's frame of a stable pose chosen per attempt
(the hand comes from above or beside the resting object, never through the table), so that most
attempts are feasible in at least one pose; feasibility is still checked per pose afterwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..collision import fibonacci_sphere

FAMILIES = ("power", "precision", "antipodal")

#: An opposition axis exists when the fingertips' spread across it is at most this fraction of the spread
#: along it (a three-finger hand at 120 degrees has none: any roll is as good).
ISOTROPY = 0.5


@dataclass
class Draw:
    """One chunk of sampled attempts (all arrays of length b)."""

    family: np.ndarray  # (b,) one of FAMILIES
    source: np.ndarray  # (b,) "surface" / "sphere" / "centre" / "pair"
    point: np.ndarray  # (b, 3) a point on the approach line, object frame
    approach: np.ndarray  # (b, 3) unit
    roll: np.ndarray  # (b,)
    preshape: np.ndarray  # (b, n_pre) DOF values, the aperture last
    backoff: np.ndarray  # (b,) m, back-off after the first touch
    pad: np.ndarray  # (b,) m: antipodal: the palm stops where it is ``pad`` short of ``point``; nan otherwise
    pose: np.ndarray  # (b,) index of the stable pose whose free half-space the approach came from

    def take(self, idx) -> "Draw":
        return Draw(*(getattr(self, f)[idx] for f in self.__dataclass_fields__))

    @classmethod
    def concat(cls, draws: list["Draw"]) -> "Draw":
        return cls(*(np.concatenate([getattr(d, f) for d in draws]) for f in cls.__dataclass_fields__))


@dataclass(frozen=True)
class Opposition:
    """Per preshape combination (rows of the planner's ``pre_combos``), the open hand's opposition.

    axis : (k, 3) unit, palm frame, perpendicular to the approach axis; nan where the fingertips have none
    gap : (k,) m, distance between the opposed fingertips' inner faces along the axis (0 where none)
    pad : (k,) m, depth along the approach axis of the opposed fingertips' pads (palm frame)
    """

    axis: np.ndarray
    gap: np.ndarray
    pad: np.ndarray

    @property
    def exists(self) -> np.ndarray:
        return np.isfinite(self.axis[:, 0])


def opposition(tips: list[np.ndarray], moved: list[np.ndarray], approach_axis: np.ndarray,
               fingers: list[np.ndarray] | None = None) -> tuple[np.ndarray, float, float]:
    """The opposition of an open hand from its fingertip links' vertices (palm frame), open (``tips``)
    and a little closed (``moved``).

    The axis is the principal direction of the fingertips' closing motions across the approach; the
    fingertips moving along it and those moving against it are the two opposed groups; the gap is
    between their inner extents from 40 mm above the pad down to the tips (over all the finger's links,
    ``fingers``, when given: a curled finger's proximal link may stand farther in than its tip), and the
    pad depth is a tenth of the tips' length below their far end along the approach (a pinch takes the
    object near the fingertips).

    Returns
    -------
    axis : (3,) unit, or nan when the motions spread as much across it as along (:data:`ISOTROPY`, a
        three-finger hand at 120 degrees) or do not oppose
    gap, pad : float, m
    """
    a = approach_axis / np.linalg.norm(approach_axis)
    v = np.array([m.mean(axis=0) - t.mean(axis=0) for t, m in zip(tips, moved)])
    v -= np.outer(v @ a, a)
    v /= np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-12)
    w, vec = np.linalg.eigh(v.T @ v)  # ascending; the approach axis has eigenvalue 0
    axis = vec[:, 2]
    across = w[1] if abs(vec[:, 1] @ a) < 0.5 else w[0]
    none = (np.full(3, np.nan), 0.0, 0.0)
    if len(tips) < 2 or w[2] <= 0 or across > ISOTROPY * w[2]:
        return none
    along = v @ axis
    forward = [t for t, s in zip(tips, along) if s > 0.5]  # closing toward +axis: on the minus side
    backward = [t for t, s in zip(tips, along) if s < -0.5]
    if not forward or not backward:
        return none
    z = np.concatenate([t @ a for t in forward + backward])
    pad = float(z.max() - 0.1 * (z.max() - z.min()))
    # the opening where the pair sits: every finger point from 40 mm above the pad to the tips
    bodies = fingers if fingers is not None else tips
    near = [b[b @ a >= pad - 0.04] for b in bodies]
    lo = [float((b @ axis).min()) for b, s in zip(near, along) if s < -0.5 and len(b)]
    hi = [float((b @ axis).max()) for b, s in zip(near, along) if s > 0.5 and len(b)]
    if not lo or not hi or min(lo) - max(hi) <= 0:
        return none
    return axis, min(lo) - max(hi), pad


@dataclass
class DrawContext:
    """What the samplers need of the object and the hand (object frame; SI units)."""

    mesh: object  # trimesh.Trimesh
    com: np.ndarray
    rho: float
    ups: np.ndarray  # (poses, 3): each stable pose's table normal in the object frame
    params: object  # graspqm.planning.sampler_params.SamplerParams
    pre_combos: np.ndarray  # (k, n_pre), aperture last
    hand_axis: np.ndarray  # (3,) approach axis, palm frame
    opposition: Opposition  # of each row of pre_combos
    mu: float  # friction coefficient of the antipodal pair test
    pair_combos: np.ndarray  # (m, n_pre): the antipodal preshapes, apertures on a fine grid, each with an opposition
    pair_opposition: Opposition  # of each row of pair_combos

    def __post_init__(self):
        v = np.asarray(self.mesh.vertices, dtype=float) - self.com
        # area-weighted second moment of the surface: the object's spread, for the power roll
        tri = np.asarray(self.mesh.triangles, dtype=float) - self.com
        w = np.asarray(self.mesh.area_faces, dtype=float)
        c = tri.mean(axis=1)
        self.spread = (c * w[:, None]).T @ c / max(w.sum(), 1e-12) if len(tri) else v.T @ v / max(len(v), 1)
        self.aperture_zero = np.isclose(self.pre_combos[:, -1], 0.0)


# ------------------------------------------------------------------------------------------- geometry


def wrap_opposition_deg(normals: np.ndarray, fingers: list, approach: np.ndarray) -> float:
    """Widest angle (deg) between the contact normals of two different fingers, seen along the approach.

    A power grasp holds across the approach only when its fingers squeeze the object from
    opposite sides: two frictional contacts resist a squeeze along the line between them
    only when that line lies inside both friction cones, so their normals, projected on the
    plane across the approach, must be at least 180 - 2 atan(mu) deg apart (127 at mu 0.5).
    The palm side pushes along the approach and opposes nothing across it.

    Parameters
    ----------
    normals : (c, 3) float, contact normals (any common frame with ``approach``)
    fingers : length c, the finger of each contact, None for a contact not on a finger
    approach : (3,) float, the approach direction in the same frame

    Returns
    -------
    float : deg in [0, 180]; -1 when fewer than two fingers have a contact whose normal has a
    component across the approach.
    """
    a = np.asarray(approach, dtype=float)
    a = a / np.linalg.norm(a)
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    across = n - np.outer(n @ a, a)
    length = np.linalg.norm(across, axis=1)
    ids = {x: i for i, x in enumerate(dict.fromkeys(fingers))}
    f = np.array([ids[x] for x in fingers], dtype=int)
    keep = (length > 1e-6) & np.array([x is not None for x in fingers], dtype=bool)
    if keep.sum() < 2:
        return -1.0
    u, f = across[keep] / length[keep, None], f[keep]
    cos = np.clip(u @ u.T, -1.0, 1.0)
    other = f[:, None] != f[None, :]
    if not other.any():
        return -1.0
    return float(np.degrees(np.arccos(cos[other].min())))


def is_power_grasp(normals: np.ndarray, links: list[str], finger_of: dict[str, str], palm_side: set[str],
                   approach: np.ndarray, min_fingers: int, opposition_deg: float) -> bool:
    """Does a closed grasp count as a power grasp (docs/candidates.md, "The fingers wrap")?

    The palm takes part and the fingers wrap: a palm-side link in contact, at least
    ``min_fingers`` fingers touching (the palm and one finger, or the knuckle plane alone,
    oppose nothing), and, when ``opposition_deg`` > 0, two of them squeezing from opposite
    sides across the approach (:func:`wrap_opposition_deg` at least ``opposition_deg``).
    ``finger_of`` maps a link to its finger (links on no finger are absent).
    """
    fingers = [finger_of.get(ln) for ln in links]
    if not palm_side.intersection(links) or len({f for f in fingers if f is not None}) < min_fingers:
        return False
    return opposition_deg <= 0 or wrap_opposition_deg(normals, fingers, approach) >= opposition_deg


def sample_surface(mesh, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted surface samples: points (n, 3) and their faces (n,) int."""
    area = np.asarray(mesh.area_faces, dtype=float)
    faces = rng.choice(len(area), size=n, p=area / area.sum())
    u, v = rng.random((2, n))
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    tri = mesh.triangles[faces]
    pts = tri[:, 0] + u[:, None] * (tri[:, 1] - tri[:, 0]) + v[:, None] * (tri[:, 2] - tri[:, 0])
    return pts, faces


def palm_rotations(approach: np.ndarray, roll: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Palm orientations whose approach ``axis`` (palm frame) points along ``approach``.

    Parameters
    ----------
    approach : (g, 3) float, unit, object frame
    roll : (g,) float, rad, about the approach direction
    axis : (3,) float, unit, the hand's approach axis in the palm frame

    Returns
    -------
    (g, 3, 3) float
        Palm -> object rotations; ``R @ axis == approach``; ``R(roll) = Rot(approach, roll) @ R(0)``.
    """
    a = approach / np.linalg.norm(approach, axis=1, keepdims=True)
    helper = np.where(np.abs(a[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    x0 = helper - np.sum(helper * a, axis=1, keepdims=True) * a
    x0 /= np.linalg.norm(x0, axis=1, keepdims=True)
    y0 = np.cross(a, x0)
    c, s = np.cos(roll)[:, None], np.sin(roll)[:, None]
    x = c * x0 + s * y0
    y = np.cross(a, x)
    frame = np.stack((x, y, a), axis=2)  # columns x, y, z = approach
    # B maps the palm's approach axis onto z, so R = frame @ B maps it onto the approach.
    B = Rotation.align_vectors([[0.0, 0.0, 1.0]], [axis])[0].as_matrix()
    return frame @ B


def aligning_roll(approach: np.ndarray, palm_axis: np.ndarray, target: np.ndarray,
                  hand_axis: np.ndarray) -> np.ndarray:
    """Rolls (b,) that turn a palm-frame direction ``palm_axis`` (b, 3) onto ``target`` (b, 3),
    both perpendicular to the approach (b, 3) (``target`` is projected first)."""
    R0 = palm_rotations(approach, np.zeros(len(approach)), hand_axis)
    c0 = np.einsum("bij,bj->bi", R0, palm_axis)
    t = target - np.sum(target * approach, axis=1, keepdims=True) * approach
    return np.arctan2(np.sum(np.cross(c0, t) * approach, axis=1), np.sum(c0 * t, axis=1))


def free_directions(rng: np.random.Generator, up: np.ndarray) -> np.ndarray:
    """Approach directions (b, 3), uniform over those that do not rise against the table normal ``up``
    (b, 3): the hand starts above or beside the resting object, never below the table."""
    b = len(up)
    d = Rotation.random(random_state=rng).apply(fibonacci_sphere(b))[rng.permutation(b)]
    rising = np.sum(d * up, axis=1) > 0
    d[rising] -= 2.0 * np.sum(d[rising] * up[rising], axis=1, keepdims=True) * up[rising]
    return d


def downward_cone(rng: np.random.Generator, up: np.ndarray, spread_deg: float) -> np.ndarray:
    """Approach directions (b, 3) within ``spread_deg`` of straight down (``-up``, b, 3), uniform in
    solid angle; at 90 degrees exactly :func:`free_directions`."""
    if spread_deg >= 90.0:
        return free_directions(rng, up)
    b = len(up)
    side = _perpendicular(rng, up)
    c = 1.0 - rng.random(b) * (1.0 - math.cos(math.radians(spread_deg)))  # cos of the angle from -up
    return -up * c[:, None] + side * np.sqrt(np.maximum(1.0 - c * c, 0.0))[:, None]


def _rolls(rng, params, b: int) -> np.ndarray:
    if params.n_rolls > 0:
        return rng.integers(params.n_rolls, size=b) * (2.0 * np.pi / params.n_rolls)
    return rng.uniform(0.0, 2.0 * np.pi, b)


def _perpendicular(rng, dirs: np.ndarray) -> np.ndarray:
    """Random unit vectors (b, 3) perpendicular to the unit ``dirs`` (b, 3), uniform in angle."""
    side = rng.normal(size=dirs.shape)
    side -= np.sum(side * dirs, axis=1, keepdims=True) * dirs
    return side / np.maximum(np.linalg.norm(side, axis=1, keepdims=True), 1e-12)


def _side_offset(rng, dirs: np.ndarray, radius: float) -> np.ndarray:
    """Offsets (b, 3) perpendicular to ``dirs``, uniform in a disc of ``radius``."""
    b = len(dirs)
    return _perpendicular(rng, dirs) * (radius * np.sqrt(rng.random(b)))[:, None]


def _poses(rng, ctx: DrawContext, b: int) -> tuple[np.ndarray, np.ndarray]:
    """A stable pose per attempt (uniform) and its table normal; +z without poses."""
    if len(ctx.ups) == 0:
        return np.full(b, -1), np.tile([0.0, 0.0, 1.0], (b, 1))
    pose = rng.integers(len(ctx.ups), size=b)
    return pose, ctx.ups[pose]


# ------------------------------------------------------------------------------------------- families


def draw_precision(rng: np.random.Generator, ctx: DrawContext, b: int) -> Draw:
    """Fingertip grasps: surface lines (against the normal) and sphere lines through the centre of mass,
    in the chosen pose's free half-space, backed off after the first touch."""
    p = ctx.params
    pose, up = _poses(rng, ctx, b)
    surface = rng.random(b) < p.surface_fraction
    pts, faces = sample_surface(ctx.mesh, b, rng)
    normals = np.asarray(ctx.mesh.face_normals, dtype=float)[faces]
    # a surface line whose hand would come from under the table is redrawn (three times at most),
    # then becomes a sphere line
    for _ in range(3):
        bad = np.flatnonzero(surface & (np.sum(normals * up, axis=1) < -0.1))
        if not bad.size:
            break
        pts[bad], f = sample_surface(ctx.mesh, bad.size, rng)
        normals[bad] = np.asarray(ctx.mesh.face_normals, dtype=float)[f]
    surface &= np.sum(normals * up, axis=1) >= -0.1
    dirs = free_directions(rng, up)
    side = _side_offset(rng, dirs, p.sphere_offset * ctx.rho)
    roll = _rolls(rng, p, b)
    pre = ctx.pre_combos[rng.integers(len(ctx.pre_combos), size=b)]
    backoff = rng.uniform(p.backoff_min, max(p.backoff_max, p.backoff_min), b)
    point = np.where(surface[:, None], pts, ctx.com + side)
    approach = np.where(surface[:, None], -normals, dirs)  # the hand faces the surface / the object
    return Draw(np.full(b, "precision", dtype=object), np.where(surface, "surface", "sphere").astype(object),
                point, approach, roll, pre, backoff, np.full(b, np.nan), pose)


def draw_power(rng: np.random.Generator, ctx: DrawContext, b: int) -> Draw:
    """Wrapping grasps: lines through (near) the centre of mass from the free half-space (within
    ``power_approach_spread_deg`` of straight down), the hand wide open, its opposition axis across the object's narrowest width seen along the approach (any roll for a
    hand without one), no back-off."""
    p = ctx.params
    pose, up = _poses(rng, ctx, b)
    dirs = downward_cone(rng, up, p.power_approach_spread_deg)
    point = ctx.com + _side_offset(rng, dirs, p.power_offset * ctx.rho)
    ok = np.flatnonzero(ctx.aperture_zero)
    combo = ok[rng.integers(len(ok), size=b)]
    pre = ctx.pre_combos[combo]
    roll = _rolls(rng, p, b)
    has = ctx.opposition.exists[combo]
    if has.any():
        # narrowest width across the approach: the minor eigenvector of the surface's spread projected
        # on the plane perpendicular to it
        P = np.eye(3)[None] - dirs[:, :, None] * dirs[:, None, :]
        S = P @ ctx.spread @ P
        w, vec = np.linalg.eigh(S)  # ascending; index 0 is the approach (eigenvalue ~0)
        minor = vec[:, :, 1]
        jitter = rng.normal(0.0, math.radians(p.power_roll_sigma_deg), b) + np.pi * rng.integers(2, size=b)
        aligned = aligning_roll(dirs, ctx.opposition.axis[combo], minor, ctx.hand_axis) + jitter
        roll = np.where(has, aligned, roll)
    return Draw(np.full(b, "power", dtype=object), np.full(b, "centre", dtype=object), point, dirs, roll, pre,
                np.zeros(b), np.full(b, np.nan), pose)


def antipodal_pairs(mesh, points: np.ndarray, normals: np.ndarray, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """For surface points with outward normals, the point where the line into the object leaves it, and
    whether the two form an antipodal pair: the segment between them lies in both friction cones
    (half-angle atan mu).

    Returns
    -------
    other : (n, 3), nan where the ray leaves nowhere
    ok : (n,) bool
    """
    n = len(points)
    other = np.full((n, 3), np.nan)
    ok = np.zeros(n, dtype=bool)
    if n == 0:
        return other, ok
    origins = points - 1e-6 * normals
    tri, ray, loc = mesh.ray.intersects_id(origins, -normals, multiple_hits=False, return_locations=True)
    if len(ray) == 0:
        return other, ok
    other[ray] = loc
    n2 = np.asarray(mesh.face_normals, dtype=float)[tri]
    axis = loc - points[ray]
    length = np.linalg.norm(axis, axis=1)
    u = axis / np.maximum(length, 1e-12)[:, None]
    cos_cone = math.cos(math.atan(mu))
    ok[ray] = (length > 1e-4) & (-(u * normals[ray]).sum(axis=1) >= cos_cone) & ((u * n2).sum(axis=1) >= cos_cone)
    return other, ok


def draw_antipodal(rng: np.random.Generator, ctx: DrawContext, b: int) -> Draw:
    """Antipodal pairs: surface samples whose line into the object leaves it inside both friction cones;
    the hand pre-closed so its opposed fingertips stand ``pair_margin`` to ``pair_margin`` + 20 mm wider
    than the pair (the tightest such aperture of a random preshape; fingers that start near the object
    sweep little), their axis on the pair, the approach perpendicular to it from the free half-space
    within ``pair_approach_spread_deg`` of straight down. An attempt that finds no pair the hand can
    span in eight tries is a ``missed_object`` line (``point`` nan)."""
    p = ctx.params
    pose, up = _poses(rng, ctx, b)
    gaps = ctx.pair_opposition.gap
    p1 = np.full((b, 3), np.nan)
    p2 = np.full((b, 3), np.nan)
    combo = np.zeros(b, dtype=int)
    todo = np.arange(b)
    for _ in range(8):
        pts, faces = sample_surface(ctx.mesh, todo.size, rng)
        nrm = np.asarray(ctx.mesh.face_normals, dtype=float)[faces]
        other, good = antipodal_pairs(ctx.mesh, pts, nrm, ctx.mu)
        need = np.linalg.norm(other - pts, axis=1) + p.pair_margin
        fits = gaps[None, :] >= need[:, None]  # (n, m)
        snug = fits & (gaps[None, :] <= need[:, None] + 0.02)
        score = rng.random(fits.shape) + 1.0 * ~snug + 2.0 * ~fits
        pick = np.argmin(np.where(snug.any(axis=1, keepdims=True), score, np.where(fits, gaps[None, :], np.inf)
                                  + 3.0), axis=1)
        good &= fits.any(axis=1)
        p1[todo[good]], p2[todo[good]], combo[todo[good]] = pts[good], other[good], pick[good]
        todo = todo[~good]
        if not todo.size:
            break
    u = p2 - p1
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)
    u[todo] = [1.0, 0.0, 0.0]
    # the approach turns about the pair's axis, within pair_approach_spread of the most downward one
    # (the table-top grasps of Dex-Net come from above; a lower one mostly meets the table)
    helper = np.where(np.abs(u[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(u, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(u, e1)
    phi = np.arctan2(np.sum(e2 * up, axis=1), np.sum(e1 * up, axis=1))  # the most upward direction about u
    k = p.n_rolls if p.n_rolls > 0 else 0
    frac = (rng.integers(k, size=b) + 0.5) / k if k else rng.random(b)
    theta = phi + np.pi + math.radians(p.pair_approach_spread_deg) * (2.0 * frac - 1.0)
    dirs = np.cos(theta)[:, None] * e1 + np.sin(theta)[:, None] * e2
    axis = ctx.pair_opposition.axis[combo]
    roll = aligning_roll(dirs, axis, u, ctx.hand_axis) + np.pi * rng.integers(2, size=b)
    point = 0.5 * (p1 + p2)
    return Draw(np.full(b, "antipodal", dtype=object), np.full(b, "pair", dtype=object), point, dirs, roll,
                ctx.pair_combos[combo], np.zeros(b), ctx.pair_opposition.pad[combo], pose)


SAMPLERS = {"power": draw_power, "precision": draw_precision, "antipodal": draw_antipodal}


def draw_families(rng: np.random.Generator, ctx: DrawContext, family: np.ndarray) -> Draw:
    """One attempt per entry of ``family`` (b,): each family's rows drawn by its sampler, in
    :data:`FAMILIES` order, put back in the order of ``family``."""
    parts, where = [], []
    for name in FAMILIES:
        idx = np.flatnonzero(family == name)
        if idx.size:
            parts.append(SAMPLERS[name](rng, ctx, idx.size))
            where.append(idx)
    return Draw.concat(parts).take(np.argsort(np.concatenate(where), kind="stable"))


def draw(rng: np.random.Generator, ctx: DrawContext, shares: dict[str, float], b: int) -> Draw:
    """A chunk of ``b`` attempts, each attempt's family drawn by ``shares``."""
    names = [f for f in FAMILIES if shares.get(f, 0) > 0]
    w = np.array([shares[f] for f in names], dtype=float)
    return draw_families(rng, ctx, np.asarray(names, dtype=object)[rng.choice(len(names), size=b, p=w / w.sum())])
