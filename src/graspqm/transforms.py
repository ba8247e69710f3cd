"""Rigid transforms as (..., 4, 4) matrices, batched over leading axes."""

from __future__ import annotations

import numpy as np


def pose_matrix(R: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The transforms of rotations ``R`` (..., 3, 3) and translations ``x`` (..., 3)."""
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3], T[..., :3, 3], T[..., 3, 3] = R, x, 1.0
    return T


def inverse_pose(T: np.ndarray) -> np.ndarray:
    """The inverses of rigid transforms ``T`` (..., 4, 4)."""
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return pose_matrix(Rt, -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3]))
