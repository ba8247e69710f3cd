"""Candidate grasps of a hand on an object: sampling, approach, closing, contacts, feasibility.

For one hand x object, :func:`sample_candidates` draws approach lines, moves the open
hand in along each line until it is about to touch the object, backs off a random
little, closes the fingers (:mod:`graspqm.planning.closing`), reads the contacts off the
object's surface and keeps the candidate when it has at least two contacts, no link
penetrates the object and no two fingers overlap. It also records, per stable pose of the object, whether
the hand clears the table along the approach and at the grasp (``feasible``).

The table it returns is ``results/{hand}/{object}/candidates.parquet``; its columns
are documented in ``docs/candidates.md``. Everything is seeded by
``graspqm.rng.stream(seed, "candidates", hand, object)``: the same seed gives the same
table, row for row.

Frames: the palm frame's approach axis is the sidecar's ``approach_axis``; all
collision queries run in the palm frame (the object is moved, the hand's links are
placed straight from forward kinematics); results are stored in the object frame.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from ..collision import ObjectCollider, fibonacci_sphere, penetration_depth
from ..errors import InputError
from ..geometry import hand_geometry
from ..hands import check_families
from ..kinematics import fk
from ..rng import stream
from ..transforms import inverse_pose, pose_matrix
from .approach import ApproachMixin
from .closing import make_strategy
from .families import (FAMILIES, Draw, DrawContext, Opposition, is_power_grasp, opposition, palm_rotations,
                       sample_surface)
from .families import draw as draw_attempts
from .families import draw_families
from .feasibility import FeasibilityMixin
from .sampler_params import SamplerParams

LOG = logging.getLogger("graspqm.planning.candidates")

#: Name of the pre-grasp aperture among the preshape draws (see HandModel.apertures).
APERTURE = "aperture"
#: Rejection reasons, in the order the summary table lists them.
REASONS = ("missed_object", "approach_collision", "too_few_contacts", "penetration", "self_collision",
           "infeasible_in_every_pose", "family_not_met")

#: Attempts drawn and processed together: the first chunk, and the smallest and largest
#: later ones. Part of the sampling stream's layout, so changing them changes which
#: candidates a seed gives.
CHUNK = 128
CHUNK_RANGE = (64, 512)


def _chunk_size(need: int, accepted: int, attempts: int) -> int:
    """Attempts in the next chunk: about 1.25 times what the acceptance so far says the
    ``need`` still missing will take, in steps of 64 within :data:`CHUNK_RANGE`. Large
    chunks spread the per-chunk numpy work (most of an attempt's cost when the acceptance
    is a few per cent); the bound near the end keeps the attempts drawn past the last
    needed candidate few."""
    if attempts == 0:
        return CHUNK
    lo, hi = CHUNK_RANGE
    if accepted == 0:
        return hi
    return int(min(hi, max(lo, 64 * math.ceil(1.25 * need * attempts / accepted / 64))))


# ----------------------------------------------------------------------------------
# the planner


def merge_contacts(points: np.ndarray, normals: np.ndarray, links: list[str], radius: float):
    """Merge contacts of the same link closer than ``radius``: the first of each group stays.

    Parameters
    ----------
    points, normals : (n, 3) float
    links : list of str, (n,)
    radius : float, m

    Returns
    -------
    points, normals : (k, 3) float
    links : list of str, (k,)
    """
    keep = []
    for i in range(len(links)):
        if not any(links[j] == links[i] and np.linalg.norm(points[i] - points[j]) < radius for j in keep):
            keep.append(i)
    return points[keep], normals[keep], [links[i] for i in keep]


@dataclass
class GraspResult:
    """Closing at given poses: ``q_final`` (k, n_q); ``contacts`` per grasp a tuple
    (points (n, 3), inward normals (n, 3), links (n,)) in the object frame;
    ``penetrating`` (k,) bool (deeper than ``max_penetration`` or a link inside);
    ``frames`` link frames (palm frame) after closing; ``on_table`` (k,) bool, the table of
    ``pose`` stopped a link."""

    q_final: np.ndarray
    contacts: list
    penetrating: np.ndarray
    frames: dict
    on_table: np.ndarray


class CandidateSampler(ApproachMixin, FeasibilityMixin):
    """The planner for one hand x object; :func:`sample_candidates` drives it.

    Parameters
    ----------
    hand : graspqm.hands.HandModel
    obj : graspqm.objects.ObjectModel
        Needs ``mesh``, ``name`` and ``properties`` (``com``, ``rho``, ``stable_poses``).
    params : SamplerParams
    """

    def __init__(self, hand, obj, params: SamplerParams):
        self.hand, self.obj, self.params = hand, obj, params
        self.mesh = obj.mesh
        self.com = np.asarray(obj.properties.com, dtype=float)
        self.rho = float(obj.properties.rho)
        self.poses = [np.asarray(sp.transform, dtype=float) for sp in obj.properties.stable_poses]
        self.pose_ids = [int(sp.id) for sp in obj.properties.stable_poses]
        self.collider = ObjectCollider(self.mesh)
        self.geometry = hand_geometry(hand)
        self.links = list(self.geometry)
        self.contact_links = [ln for ln in hand.contact_links if ln in self.geometry]
        self.strategy = make_strategy(hand, self.geometry, tol=params.touch_tol)
        self.axis = np.asarray(hand.approach_axis, dtype=float)
        self.pre_dofs = [d.name for d in hand.dofs if d.role == "preshape" and d.name in hand.preshapes]
        self.pre_grids = [np.asarray(hand.preshapes[d], dtype=float) for d in self.pre_dofs]
        # the pre-grasp aperture is drawn like a preshape DOF (column ``pre_aperture``)
        self.pre_dofs.append(APERTURE)
        self.pre_grids.append(hand.apertures)
        self.a_open = hand.open_dofs()
        self._close_k = [k for k, d in enumerate(hand.dofs) if d.role == "close"]
        self._a_closed_end = hand.open_dofs(1.0)
        # link pairs on different fingers: the kinematic closing stops a finger at the object
        # only, so two fingers may pass through each other (and a preshape may cross them)
        finger_of = {ln: f for f, spec in hand.fingers.items() for ln in spec.links if ln in self.geometry}
        self._finger_of = finger_of
        self._palm_side = set(hand.palm_side_links)
        self._finger_pairs = [(a, b) for i, a in enumerate(finger_of) for b in list(finger_of)[i + 1:]
                              if finger_of[a] != finger_of[b]]
        self.pre_combos, self.preshapes_dropped = self._preshape_combos()
        self._z_front = self._palm_front()
        self.shares = self._shares(params.families)
        pair_combos, pair_opp = self._pair_combos() if self.shares.get("antipodal", 0) > 0 else (
            self.pre_combos[:0], Opposition(np.zeros((0, 3)), np.zeros(0), np.zeros(0)))
        self.context = DrawContext(self.mesh, self.com, self.rho,
                                   np.array([T[2, :3] for T in self.poses]).reshape(-1, 3), params,
                                   self.pre_combos, self.axis, self._opposition(self.pre_combos), params.pair_mu,
                                   pair_combos, pair_opp)
        if self.shares.get("antipodal", 0) > 0 and not len(pair_combos):
            raise InputError(hand.sidecar_path, "no preshape puts two fingers opposite each other, so the "
                             "antipodal family has nothing to align with the pair", "families.antipodal")
        # _vertices concatenates the links' hull vertices by size, so that the k-DOP windows
        # reduce each group of equal-sized links in one call: (link columns, start, links, size)
        sizes = [len(self.geometry[ln].outer) for ln in self.links]
        self._vertex_order = sorted(range(len(self.links)), key=lambda k: sizes[k])
        self._dop_groups, start = [], 0
        for m in sorted(set(sizes) - {0}):
            cols = [k for k in self._vertex_order if sizes[k] == m]
            self._dop_groups.append((cols, start, len(cols), m))
            start += len(cols) * m

    # -- helpers ---------------------------------------------------------------------
    def _shares(self, asked: dict | None) -> dict[str, float]:
        """The family shares: the config's ``candidates.families`` when given (checked against what the
        hand can do), else the sidecar's."""
        if asked is None:
            return {f: fam.share for f, fam in self.hand.families.items()}
        if not isinstance(asked, dict) or not asked:
            raise InputError(None, f"expected a mapping of family -> share, families are {list(FAMILIES)}",
                             "candidates.families")
        check_families(self.hand, asked, None, "candidates.families")
        shares = {str(f): float(v) for f, v in asked.items()}
        if any(v < 0 for v in shares.values()) or sum(shares.values()) <= 0:
            raise InputError(None, f"shares must be >= 0 and not all 0, got {asked}", "candidates.families")
        return shares

    def _pair_combos(self) -> tuple[np.ndarray, Opposition]:
        """The antipodal family's preshapes: the preshape grids with the aperture on a fine grid (every
        5 % of the travel up to half of it: a pinch, not a fist), keeping those with an opposition whose fingers do not cross."""
        grids = [*self.pre_grids[:-1], np.arange(0.0, 0.501, 0.05)]
        combos = np.stack(np.meshgrid(*grids, indexing="ij"), axis=-1).reshape(-1, len(grids))
        opp = self._opposition(combos)
        keep = opp.exists
        keep[keep] = ~self.self_collision(fk(self.hand, self.q_open(combos[keep])))
        return combos[keep], Opposition(opp.axis[keep], opp.gap[keep], opp.pad[keep])

    def _opposition(self, combos: np.ndarray) -> Opposition:
        """Each preshape combination's :class:`graspqm.planning.families.Opposition` (fingertip links, open hand)."""
        q0 = self.q_open(combos)
        frames = fk(self.hand, q0)
        # a little closed: every close DOF 5 % of its travel on
        pre = combos.copy()
        pre[:, -1] = np.minimum(pre[:, -1] + 0.05, 0.999)
        moved = fk(self.hand, self.q_open(pre))
        fingers = [[ln for ln in spec.links if ln in self.geometry] for spec in self.hand.fingers.values()]
        fingers = [f for f in fingers if f]
        axes, gaps, pads = [], [], []

        def placed(F, ln, r):
            return self.geometry[ln].vertices @ F[ln][r, :3, :3].T + F[ln][r, :3, 3]

        for r in range(len(combos)):
            V = [placed(frames, f[-1], r) for f in fingers]
            M = [placed(moved, f[-1], r) for f in fingers]
            B = [np.concatenate([placed(frames, ln, r) for ln in f]) for f in fingers]
            a, g, d = opposition(V, M, self.axis, B)
            axes.append(a)
            gaps.append(g)
            pads.append(d)
        return Opposition(np.array(axes).reshape(-1, 3), np.array(gaps), np.array(pads))

    def q_open(self, pre: np.ndarray, power: np.ndarray | None = None) -> np.ndarray:
        """(b, n_q) joint values: fingers open, preshape DOFs at ``pre`` (b, n_pre); rows where
        ``power`` (b,) bool open the hand the power family's way (:meth:`HandModel.family_open_dofs`)."""
        pre = np.atleast_2d(np.asarray(pre, dtype=float))
        if pre.shape[1] == len(self.pre_dofs) - 1:  # no aperture given: fully open
            pre = np.column_stack([pre, np.zeros(len(pre))])
        a = np.repeat(self.a_open[None], len(pre), axis=0)
        if power is not None and np.any(power):
            a[np.asarray(power, dtype=bool)] = self.hand.family_open_dofs("power")
        for j, dn in enumerate(self.pre_dofs):
            if dn == APERTURE:
                k = self._close_k
                a[:, k] += pre[:, j, None] * (self._a_closed_end[k] - self.a_open[k])
            else:
                a[:, self.hand.dof_index(dn)] = pre[:, j]
        return self.hand.q_from_a(a)

    def _preshape_combos(self) -> tuple[np.ndarray, int]:
        """Every combination of the preshape grids the open hand can take: (k, n_pre), and
        how many were dropped because two fingers would cross (at the SDH's larger
        apertures the fingertips meet in front of the palm). Attempts draw one of these
        uniformly; a preshape the real hand cannot take is not a grasp attempt.
        """
        grids = self.pre_grids
        combos = np.stack(np.meshgrid(*grids, indexing="ij"), axis=-1).reshape(-1, len(grids))
        crossed = self.self_collision(fk(self.hand, self.q_open(combos)))
        if crossed.all():
            raise InputError(self.hand.sidecar_path, "every combination of the preshapes and apertures crosses "
                             "two fingers in the open hand", "preshapes")
        if crossed.any():
            LOG.info("%s: %d of %d preshape combinations cross two fingers and are not drawn", self.hand.name,
                     int(crossed.sum()), len(combos))
        return combos[~crossed], int(crossed.sum())

    def self_collision(self, frames: dict) -> np.ndarray:
        """Whether links of two different fingers overlap deeper than ``max_penetration``: (b,) bool.

        Parameters
        ----------
        frames : dict of str to (b, 4, 4) float
            Link frames (palm frame), e.g. ``fk(hand, q)``.
        """
        nb = len(next(iter(frames.values())))
        out = np.zeros(nb, dtype=bool)
        limit = self.params.max_penetration
        for r in range(nb):
            for a, b in self._finger_pairs:
                ga, gb = self.geometry[a], self.geometry[b]
                ga.set_transform(frames[a][r])
                gb.set_transform(frames[b][r])
                if penetration_depth(ga.objects, gb.objects) > limit:
                    out[r] = True
                    break
        return out

    # -- one chunk -------------------------------------------------------------------
    def _prepare(self, draw: Draw) -> dict:
        """The cheap, vectorised part of an attempt: palm orientations, open joints, approach line,
        k-DOP windows and, with ``require_feasible``, the exact pre-approach feasibility cap."""
        nopair = ~np.isfinite(draw.point).all(axis=1)  # an antipodal draw that found no pair
        draw.point[nopair] = self.com
        R = palm_rotations(draw.approach, draw.roll, self.axis)
        q_open = self.q_open(draw.preshape, draw.family == "power")
        frames = fk(self.hand, q_open)
        x0, s0, travel, V = self._lines(draw, R, frames)
        # antipodal: the palm stops where the fingertip pads reach the pair's midpoint
        stop = s0 - draw.pad
        paired = np.isfinite(stop)
        # No link can touch the object outside the travel window where its k-DOP meets the
        # object's: the approach starts at the first, and a line with none misses the object.
        enter, leave = self._kdop_windows(self._vertices(frames, outer=True), R, x0, draw.approach)
        first = enter.min(axis=1)
        missed = ~(first <= travel) & ~paired | nopair
        # Exact pre-approach feasibility: the lines on which no grasp position can let the open
        # hand clear the table in any stable pose need no approach; the others stop their approach
        # once past the last position that could.
        # an antipodal grasp may lie before any first touch (the pads straddle the pair untouched)
        cap = (self._feasible_cap(V, R, x0, draw, s0, np.fmin(first, stop)) if self.params.require_feasible
               else np.full(len(R), np.inf))
        return dict(R=R, q_open=q_open, frames=frames, x0=x0, s0=s0, travel=travel, stop=stop, paired=paired,
                    enter=enter, leave=leave, missed=missed, cap=cap)

    def run_chunk(self, draw: Draw, rng: np.random.Generator | None = None):
        """Plan a chunk of attempts.

        With ``rng``, a line along which the open hand meets the table in every stable pose (or
        misses the object) is drawn again for the same family, up to ``free_redraws`` times: the
        attempts are drawn from the lines the table leaves free. The redraws are counted
        (:attr:`redrawn`), not counted as attempts.

        Returns
        -------
        rows : list of dict
            One per accepted attempt, in attempt order (without ``candidate``/``grasp_id``).
        outcome : (b,) object
            Per attempt: ``"accepted"`` or the rejection reason.
        """
        p = self.params
        nb = len(draw.roll)
        outcome = np.full(nb, "accepted", dtype=object)
        g = self._prepare(draw)
        self.redrawn = 0
        for _ in range(p.free_redraws if rng is not None else 0):
            bad = np.flatnonzero(g["missed"] | (g["cap"] < 0))
            if not bad.size:
                break
            new = draw_families(rng, self.context, draw.family[bad])
            gn = self._prepare(new)
            self.redrawn += bad.size
            for f in draw.__dataclass_fields__:
                getattr(draw, f)[bad] = getattr(new, f)
            for k, v in g.items():
                if isinstance(v, dict):
                    for ln in v:
                        v[ln][bad] = gn[k][ln]
                else:
                    v[bad] = gn[k]
        R, q_open, frames, x0, s0, travel = (g[k] for k in ("R", "q_open", "frames", "x0", "s0", "travel"))
        stop, paired, enter, leave, missed, cap = (g[k] for k in ("stop", "paired", "enter", "leave", "missed", "cap"))
        outcome[missed] = "missed_object"
        outcome[(cap < 0) & ~missed] = "infeasible_in_every_pose"
        hit = np.full(nb, np.nan)
        blocked = np.zeros(nb, dtype=bool)
        for b in np.flatnonzero((cap >= 0) & ~missed):
            # antipodal: up to the pair whatever the cap, so that which reason rejects an attempt does
            # not depend on the bound (blocked before the pair first, then the table)
            beyond = stop[b] if paired[b] else cap[b]
            t = self._approach(R[b], x0[b], travel[b], frames, b, beyond=beyond, window=(enter[b], leave[b]))
            if paired[b] and (t is None or t == np.inf or t >= stop[b] - p.pair_depth_tol):
                if min(stop[b], t if t is not None else np.inf) > cap[b]:
                    outcome[b] = "infeasible_in_every_pose"  # the grasp lies past the last feasible position
                else:
                    hit[b] = min(stop[b], t if t is not None else np.inf)  # the pads on the pair, or a touch just short
            elif t == np.inf:
                outcome[b] = "infeasible_in_every_pose"  # no touch before the last feasible grasp position
            elif t is None:
                outcome[b] = "missed_object"
            elif t <= 0.0:
                outcome[b] = "approach_collision"
            else:
                hit[b] = t
                # antipodal and blocked before the fingertips reach the pair: rejected after the
                # feasibility check, so that the reason does not depend on the pre-approach bound
                blocked[b] = paired[b]
        idx = np.flatnonzero(np.isfinite(hit))
        if idx.size == 0:
            return [], outcome
        t_grasp = np.where(paired[idx], hit[idx], np.maximum(hit[idx] - draw.backoff[idx], 0.0))
        x_grasp = x0[idx] + t_grasp[:, None] * draw.approach[idx]
        T_op = pose_matrix(R[idx], x_grasp)  # palm -> object at the grasp
        fo = {ln: frames[ln][idx] for ln in self.links}
        open_clear = self.feasibility(T_op, fo, fo)  # (k, poses): the open hand's sweep clears the table
        if p.require_feasible:
            # Cheap first: the open hand's sweep alone already hits the table in every pose,
            # whatever the closing does; skip closing those.
            reachable = open_clear.any(axis=1)
            outcome[idx[~reachable]] = "infeasible_in_every_pose"
            idx, x_grasp, T_op, open_clear = idx[reachable], x_grasp[reachable], T_op[reachable], open_clear[reachable]
            if idx.size == 0:
                return [], outcome
        # The table that stops the fingers while closing: the drawn pose's, or, where the open hand
        # does not clear it there, the first pose's whose table it clears.
        drawn = draw.pose[idx].astype(int)
        if open_clear.shape[1]:
            ok_drawn = open_clear[np.arange(len(idx)), drawn]
            table_pose = np.where(ok_drawn | ~open_clear.any(axis=1), drawn, open_clear.argmax(axis=1))
        else:
            table_pose = drawn
        stopped = blocked[idx]
        outcome[idx[stopped]] = "family_not_met"
        idx, x_grasp, T_op, table_pose = idx[~stopped], x_grasp[~stopped], T_op[~stopped], table_pose[~stopped]
        if idx.size == 0:
            return [], outcome
        # Closing cannot make contacts with links that cannot reach the object: with fewer
        # than two such links the candidate is rejected before closing (exact, see
        # ClosingStrategy.reachable; it only saves the closing of hopeless candidates).
        fo = {ln: frames[ln][idx] for ln in self.links}
        count, reach = self.reachable_contacts(T_op, q_open[idx], fo)
        few0 = count < 2
        outcome[idx[few0]] = "too_few_contacts"
        idx, x_grasp, T_op, reach, table_pose = (idx[~few0], x_grasp[~few0], T_op[~few0], reach[~few0],
                                                 table_pose[~few0])
        if idx.size == 0:
            return [], outcome
        res = self.grasp(T_op, q_open[idx], reach, table_pose if p.table_stops_fingers else None)
        q_final, contacts = res.q_final, res.contacts
        n_c = np.array([len(c[2]) for c in contacts])
        bad = res.penetrating
        few = (n_c < 2) & ~bad
        outcome[idx[bad]] = "penetration"
        outcome[idx[few]] = "too_few_contacts"
        ok = ~(bad | few)
        # the closed fingers must not pass through each other either
        crossed_final = np.zeros(len(idx), dtype=bool)
        if ok.any():
            crossed_final[ok] = self.self_collision({ln: F[ok] for ln, F in res.frames.items()})
        outcome[idx[crossed_final]] = "self_collision"
        ok &= ~crossed_final
        power = ok & (draw.family[idx] == "power")
        for r in np.flatnonzero(power):
            _, nrm, lks = contacts[r]
            if not is_power_grasp(nrm, lks, self._finger_of, self._palm_side, T_op[r, :3, :3] @ self.axis,
                                  p.power_min_fingers, p.power_opposition_deg):
                outcome[idx[r]] = "family_not_met"
                ok[r] = False
        fo = {ln: frames[ln][idx] for ln in self.links}
        feasible = self.feasibility(T_op, fo, res.frames)
        # A grasp a table stopped is that pose's only: in another pose the physics closes the
        # stopped finger on, to another grasp than the planned one.
        table_pose = np.where(res.on_table, table_pose, -1)
        if feasible.shape[1]:
            feasible &= (table_pose[:, None] < 0) | (np.arange(feasible.shape[1]) == table_pose[:, None])
        if p.require_feasible:  # the paper's step 3: only a candidate the robot could try is selected
            nowhere = ok & ~feasible.any(axis=1)
            outcome[idx[nowhere]] = "infeasible_in_every_pose"
            ok &= ~nowhere
        rows = []
        for r in np.flatnonzero(ok):
            b = idx[r]
            quat = Rotation.from_matrix(T_op[r, :3, :3]).as_quat()
            pts, nrm, lks = contacts[r]
            row = {
                "px": float(x_grasp[r, 0]), "py": float(x_grasp[r, 1]), "pz": float(x_grasp[r, 2]),
                "qx": float(quat[0]), "qy": float(quat[1]), "qz": float(quat[2]), "qw": float(quat[3]),
                "standoff": float(p.standoff),
                "q_open": q_open[b].tolist(), "q_final": q_final[r].tolist(),
            }
            for j, dn in enumerate(self.pre_dofs):
                row[f"pre_{dn}"] = float(draw.preshape[b, j])
            row.update({
                "family": str(draw.family[b]), "roll": float(draw.roll[b]), "source": str(draw.source[b]),
                "n_contacts": int(len(lks)),
                "contact_points": pts.ravel().tolist(), "contact_normals": nrm.ravel().tolist(),
                "contact_links": list(lks),
                "feasible": feasible[r].tolist(), "n_feasible": int(feasible[r].sum()),
                "table_pose": int(table_pose[r]),
            })
            rows.append(row)
        return rows, outcome

    @property
    def _reach_tol(self) -> float:
        """Within this of the object (m) a link may count as a contact or touch."""
        return max(self.params.contact_tol, self.params.touch_tol) + 1e-6

    def reachable_contacts(self, T_op: np.ndarray, q_open: np.ndarray, frames_open: dict,
                           need: int = 2) -> tuple[np.ndarray, np.ndarray]:
        """How many contact links could touch the object at the end of closing.

        Finger links whose closing sweep reaches the object, plus the other contact links
        (the palm) already within the contact tolerance: they do not move while closing.
        An upper bound of the contact count (one contact per link after merging), whose
        comparison with ``need`` is exact: the cheap tests (k-DOP, hull bound) come first
        for every link, and the exact ones are asked only while they can change it.

        Returns
        -------
        count : (k,) int
            ``count < need`` exactly where fewer than ``need`` contact links can touch.
        reach : (k, len(strategy.link_order)) bool
            The finger links' :meth:`ClosingStrategy.reachable` (exact where
            ``count >= need``), for ``close(reach=)``.
        """
        tol = self._reach_tol
        T_op = np.asarray(T_op, dtype=float).reshape(-1, 4, 4)
        T_po = inverse_pose(T_op)
        order = self.strategy.link_order
        static = [ln for ln in self.contact_links if ln not in order]
        maybe = np.zeros((len(T_op), len(static)), dtype=bool)  # static links the cheap tests keep
        for i, ln in enumerate(static):  # the k-DOP gap first, for all candidates at once
            M = T_op @ frames_open[ln]
            pts = np.einsum("kij,vj->kvi", M[:, :3, :3], self.geometry[ln].vertices) + M[:, None, :3, 3]
            maybe[:, i] = self.collider.kdop_gap(pts) <= tol

        def kept(rows, test):
            """``test(link)`` of every static link still in ``maybe``, for candidates ``rows``."""
            out = np.zeros_like(maybe)
            for r in rows:
                self.collider.set_pose(T_po[r])
                for i in np.flatnonzero(maybe[r]):
                    geo = self.geometry[static[i]]
                    geo.set_transform(frames_open[static[i]][r])
                    out[r, i] = test(geo)
            return out

        maybe = kept(np.flatnonzero(maybe.any(axis=1)), lambda geo: not self.collider.apart(geo, tol))
        counted = np.array([ln in self.contact_links for ln in order], dtype=bool)
        reach = self.strategy.reachable(q_open, T_po, self.collider, tol, need=need - maybe.sum(axis=1),
                                        counted=counted)
        fingers = reach[:, counted].sum(axis=1)
        count = fingers + maybe.sum(axis=1)
        # the static links' exact test only where it decides: enough fingers already, or too few
        # even with every static link the cheap tests kept, need none
        rows = np.flatnonzero((fingers < need) & (count >= need))
        near = kept(rows, lambda geo: self.collider.min_distance([geo]) <= tol)
        count[rows] -= (maybe & ~near)[rows].sum(axis=1)
        return count, reach

    def grasp(self, T_op: np.ndarray, q_open: np.ndarray, reach: np.ndarray | None = None,
              pose: np.ndarray | None = None) -> "GraspResult":
        """Close the hand at given palm poses and read the contacts (no approach, no sampling).

        Parameters
        ----------
        T_op : (k, 4, 4) float
            Palm frame -> object frame at the grasp.
        q_open : (k, n_q) float
            Joint values before closing.
        reach : (k, links) bool, optional
            Which finger links can reach the object (see ClosingStrategy.close).
        pose : (k,) int, optional
            Index of the stable pose whose table stops the fingers while closing; none: only
            the object stops them.

        Returns
        -------
        GraspResult
        """
        p = self.params
        T_op = np.asarray(T_op, dtype=float).reshape(-1, 4, 4)
        k = len(T_op)
        T_po = inverse_pose(T_op)
        tables = None if pose is None else self.tables(T_op, pose)
        closed = self.strategy.close(q_open, T_po, self.collider, reach, tables)
        frames_f = fk(self.hand, closed.q)
        # Penetration, checked afresh at the final configuration: fcl's depth where a
        # link crosses the surface, and an inside test for a link wholly inside.
        probes = []
        for ln in self.links:
            F = T_op @ frames_f[ln]
            probes.append(np.einsum("bij,vj->bvi", F[:, :3, :3], self.geometry[ln].probes) + F[:, None, :3, 3])
        probes = np.concatenate(probes, axis=1)
        inside = np.asarray(self.mesh.contains(probes.reshape(-1, 3)), dtype=bool).reshape(k, -1).any(1)
        contacts = []
        deep = np.zeros(k, dtype=bool)
        # a finger link whose closing sweep cannot reach the object ends neither in contact
        # nor in it: not measured
        order = {ln: j for j, ln in enumerate(self.strategy.link_order)}
        for r in range(k):
            self.collider.set_pose(T_po[r])
            pts, nrm, lks = [], [], []
            for ln in self.links:
                if reach is not None and ln in order and not reach[r, order[ln]]:
                    continue
                geo = self.geometry[ln]
                geo.set_transform(frames_f[ln][r])
                prox = self.collider.distance(geo, coarse=True, from_hull=False)
                if prox.colliding:
                    # touching with at most a sliver of overlap is a contact; deeper is a reject
                    if self.collider.penetration(geo) > p.max_penetration:
                        deep[r] = True
                    elif ln in self.contact_links:
                        prox = self.collider.surface_contact(geo)
                if ln in self.contact_links and prox.distance <= p.contact_tol and prox.face >= 0:
                    pts.append(T_op[r, :3, :3] @ prox.point + T_op[r, :3, 3])
                    nrm.append(-self.collider.face_normals[prox.face])
                    lks.append(ln)
            if pts:
                contacts.append(merge_contacts(np.array(pts), np.array(nrm), lks, p.merge_radius))
            else:
                contacts.append((np.zeros((0, 3)), np.zeros((0, 3)), []))
        return GraspResult(closed.q, contacts, deep | inside, frames_f, closed.on_table)


def sample_candidates(hand, obj, n_accepted: int = 100, seed: int = 0, params: SamplerParams | None = None,
                      log: logging.Logger | None = None, **overrides) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Plan candidate grasps of ``hand`` on ``obj``.

    Parameters
    ----------
    hand : graspqm.hands.HandModel
    obj : graspqm.objects.ObjectModel
    n_accepted : int
        Accepted candidates wanted (fewer when ``max_attempts`` runs out; logged).
    seed : int
        The config seed; the stream is ``stream(seed, "candidates", hand, object)``.
    params : SamplerParams, optional
        Other settings; keyword ``overrides`` replace single fields.
    log : logging.Logger, optional

    Returns
    -------
    candidates : pandas.DataFrame
        One row per accepted candidate (columns in ``docs/candidates.md``).
    summary : pandas.DataFrame
        ``family, reason, count``: ``attempts``, ``accepted`` and each of :data:`REASONS`, for
        family ``all`` and for each family drawn.
    """
    log = log or LOG
    fields = dict(vars(params)) if params is not None else {}
    fields.update(overrides)
    fields["n_accepted"] = int(n_accepted)
    params = SamplerParams(**fields)
    max_attempts = params.max_attempts if params.max_attempts is not None else 20 * params.n_accepted
    sampler = CandidateSampler(hand, obj, params)
    rng = stream(seed, "candidates", hand.name, obj.name)
    rows: list[dict] = []
    names = ["all", *(f for f in FAMILIES if sampler.shares.get(f, 0) > 0)]
    counts = {f: dict.fromkeys(("attempts", "accepted", *REASONS), 0) for f in names}
    attempts = redrawn = 0
    t0 = time.perf_counter()
    shares = dict(sampler.shares)
    retired: list[str] = []
    while len(rows) < params.n_accepted and attempts < max_attempts:
        # A family that found nothing in its first retire_after attempts on this object (the SDH's
        # power grasps on a bowl) gives its share to the others: the budget goes where grasps exist.
        for f in names[1:]:
            c = counts[f]
            if (f not in retired and params.retire_after and c["attempts"] >= params.retire_after
                    and not c["accepted"] and sum(v for g, v in shares.items() if g != f) > 0):
                retired.append(f)
                shares[f] = 0.0
                log.warning("%s x %s: the %s family found no candidate in its first %d attempts and is no "
                            "longer drawn (rejections %s)", hand.name, obj.name, f, c["attempts"],
                            {r: c[r] for r in REASONS if c[r]})
        b = min(_chunk_size(params.n_accepted - len(rows), len(rows), attempts), max_attempts - attempts)
        draw = draw_attempts(rng, sampler.context, shares, b)
        new, outcome = sampler.run_chunk(draw, rng)
        redrawn += sampler.redrawn
        need = params.n_accepted - len(rows)
        if len(new) > need:
            # Count the attempts up to the last accepted one only, so the summary
            # describes exactly the attempts that made the table.
            last = np.flatnonzero(outcome == "accepted")[need - 1]
            new, outcome = new[:need], outcome[:last + 1]
        rows.extend(new)
        fam = draw.family[:len(outcome)]
        for f in names:
            sel = outcome if f == "all" else outcome[fam == f]
            counts[f]["attempts"] += len(sel)
            for k in ("accepted", *REASONS):
                counts[f][k] += int(np.count_nonzero(sel == k))
        attempts += len(outcome)
        log.info("%s x %s: %d attempts, %d accepted (%.1f s)", hand.name, obj.name, attempts, len(rows),
                 time.perf_counter() - t0)
    if len(rows) < params.n_accepted:
        log.warning("%s x %s: only %d of %d candidates accepted after %d attempts", hand.name, obj.name,
                    len(rows), params.n_accepted, attempts)
    for f in names[1:]:
        c = counts[f]
        log.info("%s x %s: family %s accepted %d of %d attempts (%.1f %%)", hand.name, obj.name, f, c["accepted"],
                 c["attempts"], 100.0 * c["accepted"] / max(c["attempts"], 1))
        if c["attempts"] and not c["accepted"]:
            log.warning("%s x %s: the %s family found no candidate in %d attempts (rejections %s)", hand.name,
                        obj.name, f, c["attempts"], {r: c[r] for r in REASONS if c[r]})
    df = _table(rows, hand, obj, sampler.pre_dofs)
    keys = ["attempts", "accepted", *REASONS]
    summary = pd.DataFrame({"family": [*np.repeat(names, len(keys)), "all", *names],
                            "reason": keys * len(names) + ["lines_redrawn"] + ["retired"] * len(names),
                            "count": np.array([counts[f][k] for f in names for k in keys] + [redrawn, len(retired)]
                                              + [int(f in retired) for f in names[1:]], dtype=np.int64)})
    log.info("%s x %s: rejections %s", hand.name, obj.name, {r: counts["all"][r] for r in REASONS})
    return df, summary


_COLUMNS = ["grasp_id", "candidate", "hand", "object", "px", "py", "pz", "qx", "qy", "qz", "qw", "standoff",
            "q_open", "q_final"]
_TAIL = ["family", "roll", "source", "n_contacts", "contact_points", "contact_normals", "contact_links", "feasible",
         "n_feasible", "table_pose"]


def _table(rows: list[dict], hand, obj, pre_dofs: list[str]) -> pd.DataFrame:
    cols = _COLUMNS + [f"pre_{d}" for d in pre_dofs] + _TAIL
    df = pd.DataFrame(rows, columns=[c for c in cols if c not in ("grasp_id", "candidate", "hand", "object")])
    n = len(df)
    df.insert(0, "object", obj.name)
    df.insert(0, "hand", hand.name)
    df.insert(0, "candidate", np.arange(n, dtype=np.int64))
    df.insert(0, "grasp_id", [f"{hand.name}:{obj.name}:{i:05d}" for i in range(n)])
    df = df[cols]
    for c in ("n_contacts", "n_feasible", "table_pose"):
        df[c] = df[c].astype(np.int64)
    return df
