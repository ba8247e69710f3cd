"""Table clearance of a candidate: whether the hand clears the table in each stable pose of the object.

:class:`FeasibilityMixin` is part of :class:`graspqm.planning.candidates.CandidateSampler`: the
feasibility of a grasp (``feasible`` of the candidates table), at the pre-grasp, along the
approach and at the grasp, and the cap on the approach travel that the
``require_feasible`` check applies before the approach.
"""

from __future__ import annotations

import numpy as np

from ..kinematics import fk
from .families import Draw


class FeasibilityMixin:
    """The table-clearance part of :class:`graspqm.planning.candidates.CandidateSampler`."""

    def _palm_front(self) -> float:
        """Where the approach axis leaves the palm link, along the axis (m; palm frame).

        A point of the palm's surface: once it reaches the object, the hand touches. From
        one ray cast; -inf (no bound) when the axis misses the palm.
        """
        geo = self.geometry.get(self.hand.palm_link)
        if geo is None:
            return -np.inf
        F = fk(self.hand, self.q_open(np.zeros((1, len(self.pre_dofs)))))[self.hand.palm_link][0]
        mesh = geo.mesh.copy().apply_transform(F)
        origin = self.axis * (np.abs(mesh.bounds).max() * 4 + 1.0)
        loc, _, _ = mesh.ray.intersects_location(origin[None], -self.axis[None], multiple_hits=False)
        return float(loc[0] @ self.axis) if len(loc) else -np.inf

    def tables(self, T_op: np.ndarray, pose: np.ndarray) -> np.ndarray | None:
        """The table of stable pose index ``pose`` (k,) in each palm frame: (k, 4) ``(n, d)``, height
        ``n . x + d`` above the table clearance; None without stable poses."""
        if not self.poses:
            return None
        P = np.array([T[2] for T in self.poses])[np.asarray(pose, dtype=int)]  # (k, 4): up and offset, object frame
        n = np.einsum("kji,kj->ki", T_op[:, :3, :3], P[:, :3])
        d = np.einsum("kj,kj->k", T_op[:, :3, 3], P[:, :3]) + P[:, 3] - self.params.table_clearance
        return np.column_stack([n, d])

    def _lowest(self, frames: dict, T: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """Lowest hand point along each of ``normals`` (p, 3), with the palm at ``T``
        (k, 4, 4) in the object frame: (k, p). The supports of the links' hull vertices,
        without placing every vertex."""
        low = np.full((len(T), len(normals)), np.inf)
        for ln in self.links:
            M = T @ frames[ln]
            W = np.swapaxes(M[:, :3, :3], 1, 2) @ normals.T  # (k, 3, p): each normal in the link frame
            low = np.minimum(low, (self.geometry[ln].vertices @ W).min(axis=1) + M[:, :3, 3] @ normals.T)
        return low

    def _feasible_cap(self, V: np.ndarray, R: np.ndarray, x0: np.ndarray, draw: Draw, s0: np.ndarray,
                      first: np.ndarray) -> np.ndarray:
        """Per attempt, the largest approach travel (m) at whose first touch the open hand
        could clear the table in some stable pose; -inf where no travel can.

        The grasp lies at t_g = max(hit - backoff, 0) on the line. In each pose a hand
        vertex's height is linear in t, so the open hand clears the table, at the grasp
        and at the pre-grasp a standoff back, for t_g in one interval [lo_s, hi_s]. The
        first touch comes no earlier than ``first`` (the k-DOP bound) and no later than the
        moment the palm's front point (where the approach axis leaves the palm) reaches
        the surface: at the sampled point of a surface line (hit <= s0 - z_front), where a
        ray cast finds the first crossing on a sphere line. A pose whose interval misses
        the grasp's possible range is out; the cap is the largest hi_s + backoff over the
        poses left (a first touch farther on leaves every one out).
        """
        nb = len(V)
        if not self.poses:
            return np.full(nb, -np.inf)
        c, standoff = self.params.table_clearance, self.params.standoff
        a = draw.approach
        up = np.array([T[2, :3] for T in self.poses])  # (poses, 3) table normals, object frame
        # each hand vertex's height at t = 0 (R V + x0 on the normal), lowest over the hand
        low = (V @ (np.swapaxes(R, 1, 2) @ up.T)).min(axis=1) + x0 @ up.T  # (b, poses)
        lo, hi = [], []
        for i, T in enumerate(self.poses):
            n, d = T[2, :3], T[2, 3]
            worst = low[:, i] + d - c  # lowest clearance at t = 0
            rate = a @ n  # the hand rises (> 0) or sinks (< 0) as it moves in
            with np.errstate(divide="ignore", invalid="ignore"):
                lo.append(np.where(rate > 0, -worst / rate + standoff,
                                   np.where((rate < 0) | (worst >= 0), -np.inf, np.inf)))
                hi.append(np.where(rate < 0, worst / -rate, np.where((rate > 0) | (worst >= 0), np.inf, -np.inf)))
        lo, hi = np.array(lo), np.array(hi)  # (poses, b)
        earliest = np.maximum(first - draw.backoff, 0.0)

        def cap_and_alive(cross):
            tg_max = np.maximum(cross - self._z_front - draw.backoff, 0.0)
            tg_min = np.minimum(earliest, tg_max)
            alive = np.maximum(lo, tg_min) <= np.minimum(hi, tg_max)
            return np.where(alive, hi + draw.backoff, -np.inf).max(axis=0), alive, tg_min

        cross = np.where(draw.source == "surface", s0, np.inf)
        cap, alive, tg_min = cap_and_alive(cross)
        # A ray can only rule out a sphere line that some pose keeps alive now, and none
        # at its earliest grasp (no later bound can rule such a pose out).
        need = np.flatnonzero((draw.source == "sphere") & (cap >= 0) & ~(alive & (lo <= tg_min)).any(axis=0))
        if need.size and np.isfinite(self._z_front):
            cross[need] = self.collider.first_hits(draw.point[need] - s0[need, None] * a[need], a[need],
                                                   float(2.0 * (s0.max() + self.rho)))
            cap = cap_and_alive(cross)[0]
        return cap

    def feasibility(self, T_op: np.ndarray, frames_open: dict, frames_final: dict) -> np.ndarray:
        """Whether the hand clears the table in each stable pose.

        Checked at the pre-grasp (open), along the approach, and at the grasp pose open
        and closed, with the object resting in the pose.

        Parameters
        ----------
        T_op : (k, 4, 4) float
            Palm -> object at the grasp.
        frames_open, frames_final : dict of str to (k, 4, 4) float
            Link frames (palm frame) before and after closing.

        Returns
        -------
        (k, n_poses) bool
        """
        k = len(T_op)
        if not self.poses:
            return np.zeros((k, 0), dtype=bool)
        pre = T_op.copy()
        pre[:, :3, 3] -= self.params.standoff * (T_op[:, :3, :3] @ self.axis)
        fo = frames_open
        # The approach is a straight translation, so a vertex's height is linear along it
        # and lowest at one of its ends: the pre-grasp or the grasp pose. A pose's height
        # is the object frame's coordinate along its row 2 (table normal) plus offset.
        up = np.array([T[2, :3] for T in self.poses])
        low = np.minimum(np.minimum(self._lowest(fo, pre, up), self._lowest(fo, T_op, up)),
                         self._lowest(frames_final, T_op, up))
        return low + np.array([T[2, 3] for T in self.poses]) >= self.params.table_clearance
