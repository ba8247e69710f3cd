"""Resting poses of an object on a table, and their probabilities (trimesh.poses on the convex hull).

:func:`stable_poses` gives the poses :func:`graspqm.objects.prepare_object` records in
``properties.json``; facets whose normals lie within a merge angle of each other are one
pose (docs/objects.md).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

LOG = logging.getLogger(__name__)


@dataclass
class StablePose:
    """A resting pose on a table (plane z = 0).

    Attributes
    ----------
    id : int
        0 for the most probable pose, then in decreasing probability.
    transform : (4, 4) float
        Object frame -> table frame: the object rests on z = 0 with its centre of
        mass above the table origin (x = y = 0).
    probability : float
        Probability renormalised over the poses kept.
    raw_probability : float
        Probability of landing in this pose when dropped in a random orientation
        (trimesh's quasi-static estimate), summed over merged facets.
    n_facets : int
        Hull facets merged into this pose (facets whose normals are within the merge
        angle of each other: the sides of a faceted cylinder are one pose).
    upright : bool
        The pose the mesh is modelled in: resting on its base, object z up.
    """

    id: int
    transform: np.ndarray
    probability: float
    raw_probability: float
    n_facets: int = 1
    upright: bool = False


#: Hull faces above which stable poses are computed on a simplified hull, and the
#: simplified hull's size. trimesh's toppling graph costs 0.1-0.5 s for the bundled
#: objects' hulls (<= 1,700 faces) but grows faster than the face count: 9 s for a
#: 5,120-face sphere, 18 minutes were not enough for a 327,680-face one.
MAX_POSE_HULL_FACES = 2000
POSE_HULL_TARGET_FACES = 600


def bounded_hull(mesh: trimesh.Trimesh, max_faces: int = MAX_POSE_HULL_FACES,
                 target_faces: int = POSE_HULL_TARGET_FACES) -> trimesh.Trimesh | None:
    """A small convex hull approximating ``mesh``'s, or None when its own has at most ``max_faces`` faces.

    The mesh's vertices are clustered on a grid (one per cell: the one farthest from
    their centroid), the grid coarsened until the hull of the kept vertices has at most
    ``target_faces`` faces. It lies inside the true hull, within about one cell of it.
    The exact hull is only computed for meshes of at most :data:`_EXACT_HULL_VERTICES`
    vertices (qhull on 160,000 points of a sphere takes seconds).
    """
    from scipy.spatial import ConvexHull

    v = np.asarray(mesh.vertices, dtype=float)
    if len(v) <= _EXACT_HULL_VERTICES and len(ConvexHull(v).simplices) <= max_faces:
        return None
    far = np.linalg.norm(v - v.mean(axis=0), axis=1)
    v_sorted = v[np.argsort(-far, kind="stable")]
    cell = float(np.ptp(v, axis=0).max()) / 32.0
    while True:
        keys = np.floor((v_sorted - v_sorted.min(axis=0)) / cell).astype(np.int64)
        _, first = np.unique(keys, axis=0, return_index=True)
        simple = trimesh.convex.convex_hull(v_sorted[np.sort(first)])
        if len(simple.faces) <= target_faces:
            return simple
        cell *= 1.25


_EXACT_HULL_VERTICES = 20000


def _resting_transforms(mesh: trimesh.Trimesh, com: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """trimesh's stable poses of ``mesh`` (on a bounded hull when its own is large), resting on z = 0."""
    simple = bounded_hull(mesh)
    if simple is None:  # trimesh works on the hull itself
        return trimesh.poses.compute_stable_poses(mesh, center_mass=com, sigma=0.0, n_samples=1, seed=0)
    LOG.warning("stable poses: the mesh's convex hull is large (%d vertices); computed on a simplified hull "
                "of %d faces", len(mesh.vertices), len(simple.faces))
    transforms, probs = trimesh.poses.compute_stable_poses(simple, center_mass=com, sigma=0.0, n_samples=1, seed=0)
    transforms = np.asarray(transforms, dtype=float).reshape(-1, 4, 4).copy()
    v = np.asarray(mesh.vertices, dtype=float)
    for tf in transforms:  # rest the true mesh on the table (the simplified hull lies inside it)
        tf[2, 3] = -float(np.min(v @ tf[2, :3]))
    return transforms, np.asarray(probs, dtype=float)


def stable_poses(
    mesh: trimesh.Trimesh,
    com: np.ndarray,
    floor: float = 0.05,
    max_poses: int = 6,
    merge_deg: float = 15.0,
    keep_upright: bool = True,
) -> tuple[list[StablePose], float]:
    """Resting poses on a table and their probabilities (trimesh.poses).

    Stable poses depend on the convex hull only, which trimesh works on; a hull of
    more than :data:`MAX_POSE_HULL_FACES` faces (a finely tessellated convex object:
    the cost grows faster than the face count) is replaced by the hull of a
    vertex-clustered copy of it, so any face count finishes in seconds
    (:func:`bounded_hull`).

    Facets whose resting normals are within ``merge_deg`` of a neighbour's are one
    pose (chained), so the facets of a tessellated curved side count together; the
    pose keeps the transform of its most probable facet. Poses with a raw probability
    below ``floor`` are dropped, the rest capped at ``max_poses``; the most probable
    pose is always kept, and so (``keep_upright``) is the pose the mesh is modelled
    in (resting on its base, z up) when it is stable at all: a bottle is less likely
    to land upright than on its side, but upright is how it stands on the table in
    the paper. Probabilities are renormalised over the kept poses.

    Parameters
    ----------
    mesh : trimesh.Trimesh
    com : (3,) float
        Centre of mass in the object frame.

    Returns
    -------
    poses : list of StablePose
    coverage : float
        Sum of the raw probabilities kept.
    """
    transforms, probs = _resting_transforms(mesh, com)
    transforms = np.asarray(transforms, dtype=float).reshape(-1, 4, 4)
    probs = np.asarray(probs, dtype=float)
    # row 2 of each rotation: the object-frame direction that points up from the table
    up = transforms[:, 2, :3]
    if merge_deg > 0 and len(probs) > 1:
        adjacent = np.clip(up @ up.T, -1.0, 1.0) >= math.cos(math.radians(merge_deg))
        n_groups, labels = connected_components(csr_matrix(adjacent), directed=False)
    else:
        n_groups, labels = len(probs), np.arange(len(probs))
    groups = []
    for g in range(n_groups):
        members = np.flatnonzero(labels == g)
        best = int(members[np.argmax(probs[members])])
        upright = bool(np.any(up[members, 2] > 1.0 - 1e-9))
        groups.append((float(probs[members].sum()), best, len(members), upright))
    groups.sort(key=lambda x: (-x[0], x[1]))
    kept = [grp for grp in groups if grp[0] >= floor][:max_poses] or groups[:1]
    if keep_upright and not any(grp[3] for grp in kept):
        extra = [grp for grp in groups if grp[3]]
        if extra:
            kept = (kept[: max_poses - 1] if len(kept) >= max_poses else kept) + extra[:1]
    total = sum(grp[0] for grp in kept)
    poses = []
    for i, (p, best, n, upright) in enumerate(kept):
        tf = transforms[best].copy()
        centre = tf[:3, :3] @ com + tf[:3, 3]
        tf[:2, 3] -= centre[:2]  # com above the table origin
        poses.append(
            StablePose(id=i, transform=tf, probability=p / total, raw_probability=p, n_facets=n, upright=upright)
        )
    return poses, float(total)
