"""What the hands stage reports of a hand: its summary (``hand.json``), the joints pybullet sees,
and inertias out of proportion to the links' size."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

import pybullet as p

from .bullet_hand import load_bullet_hand
from .hands import HandModel
from .urdf import Link


#: A link whose largest principal inertia exceeds this many times that of a solid box of
#: its mass and bounding box is reported (a tensor in g mm^2 or a typo gives 10^3-10^9).
INERTIA_FACTOR = 10.0


def _link_box(model: HandModel, link: Link) -> np.ndarray | None:
    """Extents (3,) of the axis-aligned box around a link's collision geometry, link frame; None without any."""
    corners = []
    for g in link.collisions:
        if g.kind == "box":
            half = np.asarray(g.size, dtype=float) / 2
        elif g.kind == "cylinder":
            half = np.array([g.size[0], g.size[0], g.size[1] / 2])
        elif g.kind == "sphere":
            half = np.full(3, g.size[0])
        else:
            import trimesh

            try:
                m = trimesh.load_mesh(g.filename, process=False)
            except Exception:  # pybullet's own load reports unreadable meshes
                continue
            lo, hi = m.bounds * np.asarray(g.scale)
            box = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            corners.append(box @ g.origin[:3, :3].T + g.origin[:3, 3])
            continue
        box = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * half
        corners.append(box @ g.origin[:3, :3].T + g.origin[:3, 3])
    if not corners:
        return None
    pts = np.concatenate(corners)
    return pts.max(axis=0) - pts.min(axis=0)


def inertia_warnings(model: HandModel, factor: float = INERTIA_FACTOR) -> list[str]:
    """Links whose inertia is implausible for their mass and size: one message per link.

    A link's largest principal moment is compared with the largest of a solid box of the
    link's mass and of its collision geometry's bounding box, ``m (b^2 + c^2) / 12``; more
    than ``factor`` times it (or a negative moment) is reported.
    """
    out = []
    for link in model.urdf.links.values():
        if link.inertia is None or link.mass <= 0:
            continue
        eig = np.linalg.eigvalsh(0.5 * (link.inertia + link.inertia.T))
        if eig.min() < -1e-12 * max(abs(eig.max()), 1e-30):
            out.append(f"link {link.name}: inertia tensor has a negative principal moment {eig.min():.3g} kg m^2")
            continue
        ext = _link_box(model, link)
        if ext is None:
            continue
        a, b, c = ext
        box_max = link.mass / 12.0 * max(b * b + c * c, a * a + c * c, a * a + b * b)
        if box_max > 0 and eig.max() > factor * box_max:
            out.append(f"link {link.name}: largest principal inertia {eig.max():.3g} kg m^2 is "
                       f"{eig.max() / box_max:,.0f}x that of a solid box of its mass {link.mass:g} kg and its "
                       f"collision box {np.round(ext * 1000, 1).tolist()} mm ({box_max:.3g} kg m^2): check "
                       "<inertia> (kg m^2) in the URDF")
    return out


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def hand_summary(model: HandModel) -> dict:
    """A JSON-ready description: joints, limits, couplings, DOF roles, links, masses.

    This is ``results/hands/{hand}/hand.json``, which later stages read instead of
    re-deriving the model's facts. Paths are absolute.
    """
    return {
        "name": model.name,
        "sidecar": str(model.sidecar_path.resolve()),
        "urdf": str(Path(model.urdf_path).resolve()),
        "palm_link": model.palm_link,
        "approach_axis": model.approach_axis.tolist(),
        "closing": {"strategy": model.closing.strategy, "step_rad": model.closing.step_rad,
                    "step_m": model.closing.step_m, **model.closing.params},
        "joints": [{"name": j.name, "type": j.type, "parent": j.parent, "child": j.child,
                    "lower": j.lower, "upper": j.upper, "effort": _finite(j.effort),
                    "velocity": _finite(j.velocity), "driven_by": next(d.name for d in model.dofs if j.name in d.joints)}
                   for j in model.movable_joints],
        "fixed_joints": [j.name for j in model.urdf.joints if j.type == "fixed"],
        "dofs": [{"name": d.name, "role": d.role, "type": model.dof_type(d.name),
                  "joints": {jn: list(ro) for jn, ro in d.joints.items()},
                  "lower": float(model.dof_limits[k, 0]), "upper": float(model.dof_limits[k, 1]),
                  "open": float(model.open_dofs()[k]) if d.role == "close" else None,
                  "close_direction": d.close_direction, "max_effort": d.max_effort,
                  "strain_threshold": d.strain_threshold, **d.extra}
                 for k, d in enumerate(model.dofs)],
        "coupling": {"C": model.C.tolist(), "b": model.b.tolist()},
        "fingers": {fn: {"dofs": list(f.dofs), "joints": list(f.joints), "links": list(f.links)}
                    for fn, f in model.fingers.items()},
        "links": [{"name": n, "mass": l.mass, "n_collision": len(l.collisions),
                   "contact": n in model.contact_links} for n, l in model.urdf.links.items()],
        "contact_links": list(model.contact_links),
        "total_mass": model.total_mass,
        "preshapes": {dn: grid.tolist() for dn, grid in model.preshapes.items()},
        "apertures": model.apertures.tolist(),
        "families": {f.name: {"share": f.share, "open": f.open} for f in model.families.values()},
        "palm_side_links": list(model.palm_side_links),
        "grip": model.grip,
    }


def pybullet_joint_indices(urdf_path: str | os.PathLike) -> dict[str, int]:
    """Load a URDF in a private pybullet DIRECT client: joint name -> pybullet joint index.

    Raises
    ------
    InputError
        When pybullet cannot load the URDF.
    """
    cid = p.connect(p.DIRECT)
    try:
        return dict(load_bullet_hand(urdf_path, cid, fixed_base=True).joint_index)
    finally:
        p.disconnect(cid)
