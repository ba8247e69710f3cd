"""The approach of the candidate sampler: where each attempt's line starts, and how far the open hand moves in.

:class:`ApproachMixin` is part of :class:`graspqm.planning.candidates.CandidateSampler` (its
attributes: ``hand``, ``params``, ``geometry``, ``links``, ``collider``, ``axis``, ``com``,
``rho`` and the k-DOP groups of the hull vertices): the open hand moves in along the line
by conservative advancement, within the travel windows the k-DOPs allow.
"""

from __future__ import annotations

import math

import numpy as np

from ..collision import kdop_sweep
from ..transforms import pose_matrix
from .closing import GUARD
from .families import Draw


class ApproachMixin:
    """The approach part of :class:`graspqm.planning.candidates.CandidateSampler`."""

    def _vertices(self, frames: dict, outer: bool = False) -> np.ndarray:
        """Hand hull vertices (b, v, 3) in the palm frame; with ``outer`` the links'
        enclosing vertices (:attr:`LinkGeometry.outer`), in :attr:`_vertex_order`."""
        out = []
        for ln in (self.links[k] for k in self._vertex_order) if outer else self.links:
            F = frames[ln]
            geo = self.geometry[ln]
            V = geo.outer if outer else geo.vertices
            # one (3b, 3) x (3, v) product instead of b small ones
            out.append(np.swapaxes((F[:, :3, :3].reshape(-1, 3) @ V.T).reshape(len(F), 3, -1), 1, 2)
                       + F[:, None, :3, 3])
        return np.concatenate(out, axis=1)

    def _lines(self, draw: Draw, R: np.ndarray, frames: dict):
        """Where each attempt's approach starts and how far it may go.

        The start is where every hand point is beyond the object's bounding sphere (no
        collision possible) and at least a standoff back; the approach stops once the
        hand has passed the object.

        Returns
        -------
        x0 : (b, 3) the palm's start, object frame
        s0 : (b,) its distance back from the line's point
        travel : (b,) the longest approach
        V : (b, v, 3) the open hand's hull vertices, palm frame (:meth:`_vertices`); at the
            start, in the object frame, they are ``R V + x0``
        """
        V = self._vertices(frames)  # (b, v, 3) open hand, palm frame
        z = V @ self.axis  # (b, v): extent along the approach
        along = np.sum((draw.point - self.com) * draw.approach, axis=1)
        s0 = along + self.rho + z.max(axis=1) + self.params.standoff + 0.01
        x0 = draw.point - s0[:, None] * draw.approach
        travel = s0 - along + self.rho - z.min(axis=1)
        return x0, s0, travel, V

    def _kdop_windows(self, V: np.ndarray, R: np.ndarray, x0: np.ndarray,
                      approach: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per attempt and link, the travel window outside which the link cannot touch the object.

        Each link's enclosing vertices at the start (``R V + x0``; V (b, v, 3) palm frame,
        ``_vertices(frames, outer=True)``) projected on the object's k-DOP axes give a
        k-DOP containing the link;
        :func:`graspqm.collision.kdop_sweep` tells where it can meet the object's along
        the approach line. The rotated part of the projection is done in float32 (it is
        half the memory traffic of this, the planner's widest array) and padded by 1 um,
        far above float32's rounding at hand sizes, so the windows stay conservative.

        Returns
        -------
        enter, leave : (b, links) float; enter = inf where the link never can.
        """
        C = self.collider
        b, A = len(V), len(C.dop_axes)
        W = (np.swapaxes(R, 1, 2) @ C.dop_axes.T).astype(np.float32)  # (b, 3, A): the axes in the palm frame
        P = V.astype(np.float32) @ W  # (b, v, A)
        lo = np.full((b, len(self.links), A), np.inf)
        hi = np.full((b, len(self.links), A), -np.inf)
        for cols, start, n, m in self._dop_groups:
            block = P[:, start:start + n * m].reshape(b, n, m, A)
            lo[:, cols], hi[:, cols] = block.min(axis=2), block.max(axis=2)
        offset = (x0 @ C.dop_axes.T)[:, None]
        rate = (approach @ C.dop_axes.T)[:, None, :]
        enter, leave = kdop_sweep(lo + (offset - 1e-6), hi + (offset + 1e-6), rate, C.dop_lo, C.dop_hi)
        never = (enter > leave) | (leave < 0)
        return np.where(never, np.inf, enter), np.where(never, -np.inf, leave)

    def _approach(self, R: np.ndarray, x0: np.ndarray, travel: np.ndarray, frames: dict, b: int,
                  beyond: float = np.inf, window: tuple[np.ndarray, np.ndarray] | None = None):
        """Move candidate ``b`` in from ``x0`` until a link touches: travel t (m), None when
        it passes the object, inf once it is measured clear of the object beyond ``beyond``.

        Conservative advancement along the line (a palm step of d cannot reach the
        object), with a Newton-like guess from the nearest points' approach speed; a
        guess that ends in collision is undone and replaced by the safe step. The
        ``beyond`` test only reads the states the advancement visits anyway, so the touch
        it finds is the same with or without it. ``window``: per link the travel
        (enter, leave) outside which it cannot touch (:meth:`_kdop_windows`); the search
        starts where the first enters, and a link is only measured inside its window.
        """
        tol = self.params.touch_tol
        Rt = R.T
        base = -Rt @ x0
        n_l = len(self.links)
        enter, leave = window if window is not None else (np.zeros(n_l), np.full(n_l, np.inf))
        t, saved = max(float(enter.min()) - tol, 0.0), None
        links = list(self.geometry.values())
        unplaced = set(range(n_l))

        def place(k):  # a link is placed in the hand when first asked (most never are)
            if k in unplaced:
                unplaced.discard(k)
                links[k].set_transform(frames[self.links[k]][b])

        # Each link's last measured distance (a lower bound) and where: moving the hand by
        # dt changes it by at most |dt|, so it bounds the link later without a new query.
        known, at = np.full(n_l, -np.inf), np.zeros(n_l)
        measured = np.full(n_l, np.nan)
        T = pose_matrix(Rt, base)
        for _ in range(100):
            T[:3, 3] = base - t * self.axis
            self.collider.set_pose(T.copy())
            measured.fill(np.nan)
            bounds = np.where(t > leave, np.inf, np.maximum(enter - t, known - np.abs(t - at)))
            prox = self.collider.nearest(links, bounds, measured, place)
            got = measured == measured  # the links queried this round (not NaN)
            known[got], at[got] = measured[got], t
            if prox.colliding:
                if saved is None:
                    return t  # cannot happen from a conservative state; caught as a reject
                t, d = saved[0] + max(saved[1] - 0.5 * tol, 0.0), None
                saved = None
                continue
            d = prox.distance
            if d <= tol:
                return t
            step = d - 0.5 * tol
            if math.isfinite(float(prox.link_point.sum())):
                # the hand moves along +axis in the palm frame relative to the object
                v = float((prox.point - prox.link_point) @ self.axis) / d
                guess = (d - 0.5 * tol) / v if v > 1e-9 else np.inf
                if min(guess, d + GUARD) > step:
                    saved = (t, d)
                    step = min(guess, d + GUARD)
                else:
                    saved = None
            if t > beyond:
                return np.inf  # measured clear of the object past ``beyond``: the touch lies farther
            t += step
            if t > travel:
                return None
        return None
