"""Forward kinematics and Jacobians of a hand, vectorised over a batch of g configurations.

Everything is in the palm frame: ``fk`` gives each link's frame, ``joint_jacobian``
the velocity of points fixed on a link per joint, ``point_jacobian`` the same per
actuated DOF with the couplings folded in (column k = sum_j C[j, k] * J_j).
Revolute, continuous, prismatic and fixed joints, trees of any depth.
"""

from __future__ import annotations

import weakref

import numpy as np

from .hands import HandModel
from .urdf import MOVABLE, ancestors


class KinematicTree:
    """Precomputed tree of a hand: joints in topological order and palm offset.

    Made once per hand by :func:`kinematic_tree`, which keeps it for as long as the hand lives.
    """

    def __init__(self, model: HandModel):
        urdf = model.urdf
        qidx = {n: i for i, n in enumerate(model.joint_names)}
        children: dict[str, list] = {}
        for j in urdf.joints:
            children.setdefault(j.parent, []).append(j)
        order, stack = [], [urdf.root]
        while stack:  # depth-first from the root: parents before children
            link = stack.pop()
            for j in reversed(children.get(link, [])):
                order.append(j)
                stack.append(j.child)
        self.order = order
        self.qindex = [qidx.get(j.name, -1) for j in order]
        # The palm hangs from the root through fixed joints only (check_hand), so the
        # root's frame in the palm frame is a constant.
        T = np.eye(4)
        for j in ancestors(urdf, model.palm_link):
            T = T @ j.origin
        self.root_in_palm = np.linalg.inv(T)
        # For each link, the movable joints (q indices) that move it.
        self.movers = {ln: [qidx[j.name] for j in ancestors(urdf, ln) if j.type in MOVABLE]
                       for ln in urdf.links}
        self.root = urdf.root
        # per revolute joint the Rodrigues terms of its unit axis a: R(q) = I cos q + [a]x sin q
        # + a a^T (1 - cos q), as I, [a]x, a a^T
        self.rodrigues = {}
        for j in order:
            if j.type in MOVABLE and j.type != "prismatic":
                a = np.asarray(j.axis, dtype=float)
                K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
                self.rodrigues[j.name] = (np.eye(3), K, np.outer(a, a))


#: Each hand's tree, made on first use; owned here, so the hand model carries no kinematics state.
_TREES: "weakref.WeakKeyDictionary[HandModel, KinematicTree]" = weakref.WeakKeyDictionary()


def kinematic_tree(model: HandModel) -> KinematicTree:
    """The hand's :class:`KinematicTree`, computed once per hand object and cached."""
    tree = _TREES.get(model)
    if tree is None:
        tree = _TREES[model] = KinematicTree(model)
    return tree


def _as_batch(model: HandModel, q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        q = q[None]
    if q.ndim != 2 or q.shape[1] != model.n_q:
        raise ValueError(f"{model.name}: q must be (g, {model.n_q}), got {q.shape}")
    return q


def _frames(model: HandModel, q: np.ndarray):
    """Link frames (g, 4, 4) and joint frames (before their motion) per joint name."""
    kin = kinematic_tree(model)
    g = q.shape[0]
    links = {kin.root: np.broadcast_to(kin.root_in_palm, (g, 4, 4)).copy()}
    jframes = {}
    for j, qi in zip(kin.order, kin.qindex):
        F = links[j.parent] @ j.origin  # joint frame, (g, 4, 4)
        jframes[j.name] = F
        if j.type == "fixed":
            links[j.child] = F
            continue
        out = F.copy()
        if j.type == "prismatic":
            out[:, :3, 3] += F[:, :3, :3] @ j.axis * q[:, qi, None]
        else:
            # Rodrigues about the unit axis: scipy's Rotation costs ten times more per call,
            # and fk runs every round of every closing
            eye, K, aa = kin.rodrigues[j.name]
            c, s = np.cos(q[:, qi])[:, None, None], np.sin(q[:, qi])[:, None, None]
            R = c * eye + s * K + (1.0 - c) * aa
            out[:, :3, :3] = F[:, :3, :3] @ R
        links[j.child] = out
    return links, jframes


def fk(model: HandModel, q) -> dict[str, np.ndarray]:
    """Link frames in the palm frame.

    Parameters
    ----------
    model : HandModel
    q : (g, n_q) float, movable joint values in ``model.joint_names`` order
        (a single (n_q,) configuration is taken as g = 1)

    Returns
    -------
    dict[str, (g, 4, 4) float]
        For every link, the homogeneous transform link -> palm.
    """
    links, _ = _frames(model, _as_batch(model, q))
    return links


def joint_axes(model: HandModel, q) -> tuple[np.ndarray, np.ndarray]:
    """Origins and unit axes of the movable joints in the palm frame.

    Returns
    -------
    origins : (g, n_q, 3) float
    axes : (g, n_q, 3) float
    """
    q = _as_batch(model, q)
    _, jf = _frames(model, q)
    names = model.joint_names
    origins = np.stack([jf[n][:, :3, 3] for n in names], axis=1)
    axes = np.stack([jf[n][:, :3, :3] @ model.joint(n).axis for n in names], axis=1)
    return origins, axes


def joint_jacobian(model: HandModel, q, link: str, points) -> np.ndarray:
    """Linear velocity of a point fixed on ``link`` per unit velocity of each joint.

    Parameters
    ----------
    q : (g, n_q) float
    link : name of the link the points are fixed on
    points : (g, 3) float, palm frame (one point per configuration)

    Returns
    -------
    (g, 3, n_q) float
        Column j: ``axis_j x (p - origin_j)`` for a revolute joint, ``axis_j`` for a
        prismatic one, 0 for joints that do not move ``link``.
    """
    q = _as_batch(model, q)
    p = np.asarray(points, dtype=float).reshape(q.shape[0], 3)
    kin = kinematic_tree(model)
    if link not in kin.movers:
        raise KeyError(f"{model.name}: no link {link!r}")
    origins, axes = joint_axes(model, q)
    J = np.zeros((q.shape[0], 3, model.n_q))
    types = model.joint_types
    for i in kin.movers[link]:
        if types[i] == "prismatic":
            J[:, :, i] = axes[:, i]
        else:
            J[:, :, i] = np.cross(axes[:, i], p - origins[:, i])
    return J


def point_jacobian(model: HandModel, q, link: str, points) -> np.ndarray:
    """Linear velocity of a point fixed on ``link`` per actuated DOF, couplings folded in.

    Parameters
    ----------
    q : (g, n_q) float
    link : str
    points : (g, 3) float, palm frame

    Returns
    -------
    (g, 3, n_a) float
        ``joint_jacobian(...) @ model.C``.
    """
    return joint_jacobian(model, q, link, points) @ model.C
