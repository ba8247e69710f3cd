"""Generate the bundled hands' URDFs from their published kinematic figures.

The three hands (Barrett BH8-280, Schunk SDH, a Franka-like parallel jaw) are built
from boxes and cylinders (collision and visual the same) so that every stage, from
collision checks to pybullet, sees exactly the same geometry. Masses are split over
a link's shapes by volume and the inertia follows from the solid shapes.

Frame convention (every hand): the palm link is ``palm``; its frame origin is the
centre of the palm's contact surface; +z is the approach axis (out of the palm, the
way the straight fingers point); fingers close toward the +z axis. Figures and their
sources are in ``docs/hands.md``.

``python -m graspqm.hand_builders config/hands`` rewrites ``config/hands/*/hand.urdf``;
a unit test checks that the committed files equal this module's output.
"""

from __future__ import annotations

import itertools
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .io import write_text

MM = 1e-3
DEG = math.pi / 180.0


@dataclass(frozen=True)
class Box:
    """Solid box, ``size`` (x, y, z) in metres, centred at ``xyz`` of the link frame."""

    size: tuple[float, float, float]
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def volume(self) -> float:
        return float(np.prod(self.size))

    def inertia(self, mass: float) -> np.ndarray:
        x, y, z = self.size
        return mass / 12.0 * np.diag([y * y + z * z, x * x + z * z, x * x + y * y])

    def xml(self) -> str:
        return '<box size="{}"/>'.format(_fmt(self.size))


@dataclass(frozen=True)
class Cylinder:
    """Solid cylinder along the link's z axis, centred at ``xyz``."""

    radius: float
    length: float
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def volume(self) -> float:
        return math.pi * self.radius**2 * self.length

    def inertia(self, mass: float) -> np.ndarray:
        r, h = self.radius, self.length
        ixx = mass * (3 * r * r + h * h) / 12.0
        return np.diag([ixx, ixx, mass * r * r / 2.0])

    def xml(self) -> str:
        return '<cylinder radius="{}" length="{}"/>'.format(_fmt([self.radius]), _fmt([self.length]))


@dataclass
class LinkSpec:
    """A link: its total mass (kg) and primitive shapes in the link frame."""

    name: str
    mass: float
    shapes: list = field(default_factory=list)
    rgba: str = "0.6 0.6 0.65 1"


@dataclass
class JointSpec:
    """A URDF joint; limits in radians or metres, effort N*m or N, velocity rad/s or m/s."""

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0
    velocity: float = 0.0
    mimic: tuple[str, float, float] | None = None  # (joint, multiplier, offset)


def _fmt(values) -> str:
    # Fixed precision so the committed URDFs are byte-stable across platforms.
    out = []
    for v in values:
        s = f"{float(v):.9f}".rstrip("0").rstrip(".")
        out.append("0" if s in ("-0", "") else s)
    return " ".join(out)


def link_inertial(link: LinkSpec) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass (3,) and inertia (3, 3) about it, mass split by shape volume."""
    vols = np.array([s.volume for s in link.shapes], dtype=float)
    masses = link.mass * vols / vols.sum()
    centres = np.array([s.xyz for s in link.shapes], dtype=float)
    com = (masses[:, None] * centres).sum(axis=0) / link.mass
    inertia = np.zeros((3, 3))
    for s, m, c in zip(link.shapes, masses, centres):
        d = c - com
        inertia += s.inertia(m) + m * (d @ d * np.eye(3) - np.outer(d, d))  # parallel axes
    return com, inertia


def principal_inertia(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments (3,) and the rpy (3,) of the principal axes, sign-canonical.

    pybullet reads only ixx, iyy, izz of a URDF, so a non-diagonal tensor must be
    written as principal moments in a rotated inertial frame.
    """
    from scipy.spatial.transform import Rotation

    off = np.abs(inertia[np.triu_indices(3, 1)]).max()
    if off <= 1e-9 * np.trace(inertia):
        return np.diag(inertia).copy(), np.zeros(3)
    moments, axes = np.linalg.eigh(inertia)
    # Order the principal axes by the link axis each is closest to and point them the
    # same way, so the frame is a small rotation with a stable rpy.
    perm = max(itertools.permutations(range(3)), key=lambda pm: sum(abs(axes[k, pm[k]]) for k in range(3)))
    moments, axes = moments[list(perm)], axes[:, list(perm)]
    axes = axes * np.sign(np.diag(axes))
    if np.linalg.det(axes) < 0:  # a reflection is not a frame
        axes[:, 2] *= -1
    return moments, Rotation.from_matrix(axes).as_euler("xyz")


def _link_xml(link: LinkSpec) -> str:
    com, inertia = link_inertial(link)
    (ixx, iyy, izz), rpy = principal_inertia(inertia)
    lines = [f'  <link name="{link.name}">',
             "    <inertial>",
             f'      <origin xyz="{_fmt(com)}" rpy="{_fmt(rpy)}"/>',
             f'      <mass value="{_fmt([link.mass])}"/>',
             '      <inertia ixx="{}" ixy="0" ixz="0" iyy="{}" iyz="0" izz="{}"/>'.format(
                 f"{ixx:.4e}", f"{iyy:.4e}", f"{izz:.4e}"),
             "    </inertial>"]
    for tag in ("visual", "collision"):
        for s in link.shapes:
            lines += [f"    <{tag}>",
                      f'      <origin xyz="{_fmt(s.xyz)}" rpy="0 0 0"/>',
                      f"      <geometry>{s.xml()}</geometry>"]
            if tag == "visual":
                lines.append(f'      <material name="{link.name}_mat"><color rgba="{link.rgba}"/></material>')
            lines.append(f"    </{tag}>")
    lines.append("  </link>")
    return "\n".join(lines)


def _joint_xml(j: JointSpec) -> str:
    lines = [f'  <joint name="{j.name}" type="{j.type}">',
             f'    <parent link="{j.parent}"/>',
             f'    <child link="{j.child}"/>',
             f'    <origin xyz="{_fmt(j.xyz)}" rpy="{_fmt(j.rpy)}"/>']
    if j.type != "fixed":
        lines += [f'    <axis xyz="{_fmt(j.axis)}"/>',
                  '    <limit lower="{}" upper="{}" effort="{}" velocity="{}"/>'.format(
                      _fmt([j.lower]), _fmt([j.upper]), _fmt([j.effort]), _fmt([j.velocity]))]
        if j.mimic:
            lines.append('    <mimic joint="{}" multiplier="{}" offset="{}"/>'.format(
                j.mimic[0], _fmt([j.mimic[1]]), _fmt([j.mimic[2]])))
    lines.append("  </joint>")
    return "\n".join(lines)


def urdf_text(name: str, links: list[LinkSpec], joints: list[JointSpec], source: str) -> str:
    """The URDF document for ``links`` and ``joints`` (deterministic text)."""
    head = ['<?xml version="1.0"?>',
            f"<!-- Generated by graspqm.hand_builders: do not edit by hand. {source} -->",
            f'<robot name="{name}">']
    body = [_link_xml(l) for l in links] + [_joint_xml(j) for j in joints]
    return "\n".join(head + body + ["</robot>", ""])


# --------------------------------------------------------------------------- Barrett


def barrett() -> tuple[list[LinkSpec], list[JointSpec]]:
    """Barrett BH8-280: 8 joints (2 spread, 3 proximal, 3 distal), 4 actuated DOFs.

    Layout (palm frame, mm): spread axes of fingers 1 and 2 at (+25, 0) and (-25, 0);
    their proximal axes 50 mm from the spread axis, at (+-25, -50) at spread 0; the
    thumb's proximal axis at (0, +50). Spread 0: fingers 1 and 2 parallel, opposing the
    thumb; spread 60 deg: the three fingers at 120 deg; 90 deg: fingers 1 and 2 opposed.
    At flexion 0 the fingers lie flat, radially outward (the BH8 D-H convention); 90 deg
    points them along the approach axis. Distal joint angle is measured from the straight finger and includes GraspIt's
    42 deg built-in bend: q_distal = a / 3 + 42 deg, limits 42..90 deg (48 deg of travel).
    """
    w, t = 25 * MM, 22 * MM  # finger link width (along the flexion axis) and thickness
    l_prox, l_dist, l_knuckle = 70 * MM, 59 * MM, 50 * MM
    palm_h = 80 * MM
    links = [LinkSpec("palm", 0.65, [Box((89 * MM, 79 * MM, palm_h), (0, 0, -palm_h / 2))], "0.3 0.3 0.3 1")]
    joints: list[JointSpec] = []
    # Flexion: 140 deg in about 1 s (BH8-280 datasheet). Torques: the 20 N active
    # fingertip force (2 kg, Barrett) at the full finger length gives about 2.6 N*m at
    # the proximal joint (our estimate); the distal joint is rated +-1 N*m (Barrett's
    # fingertip torque sensor range, "20 N at 5 cm").
    flex_v, flex_e, dist_e = 140 * DEG / 1.0, 2.6, 1.0
    fingers = [  # finger, spread-axis xy, knuckle yaw (local +x = inward), spread axis sign
        ("f1", (25 * MM, 0.0), 90 * DEG, 1.0),
        ("f2", (-25 * MM, 0.0), 90 * DEG, -1.0),
        ("f3", None, -90 * DEG, 0.0),
    ]
    for k, (f, xy, yaw, sign) in enumerate(fingers, start=1):
        if xy is not None:
            links.append(LinkSpec(f"bh_{f}_knuckle", 0.05, [Cylinder(10 * MM, 20 * MM, (0, 0, -10 * MM))],
                                  "0.2 0.2 0.2 1"))
            joints.append(JointSpec(f"bh_j{k}1", "revolute", "palm", f"bh_{f}_knuckle", (xy[0], xy[1], 0.0),
                                    (0, 0, yaw), (0, 0, sign), 0.0, math.pi, 0.5, math.pi / 0.5))
            parent, origin, rpy = f"bh_{f}_knuckle", (-l_knuckle, 0.0, 0.0), (0.0, -90 * DEG, 0.0)
        else:
            parent, origin, rpy = "palm", (0.0, l_knuckle, 0.0), (0.0, -90 * DEG, yaw)
        links.append(LinkSpec(f"bh_{f}_prox", 0.1, [Box((t, w, l_prox), (0, 0, l_prox / 2))]))
        links.append(LinkSpec(f"bh_{f}_dist", 0.05, [Box((t, w * 0.88, l_dist), (0, 0, l_dist / 2))]))
        # Barrett's D-H table (BH8 manual, "Finger Kinematics"): at joint 2 = 0 the proximal link
        # lies in the palm plane pointing radially outward (the fully open, flat hand); flexion
        # about local +y swings it up through the approach axis (90 deg) and inward (140 deg).
        joints.append(JointSpec(f"bh_j{k}2", "revolute", parent, f"bh_{f}_prox", origin, rpy, (0, 1, 0),
                                0.0, 140 * DEG, flex_e, flex_v))
        joints.append(JointSpec(f"bh_j{k}3", "revolute", f"bh_{f}_prox", f"bh_{f}_dist", (0, 0, l_prox),
                                (0, 0, 0), (0, 1, 0), 42 * DEG, 90 * DEG, dist_e, flex_v / 3))
    return links, joints


# --------------------------------------------------------------------------- SDH


def sdh() -> tuple[list[LinkSpec], list[JointSpec]]:
    """Schunk SDH: 7 joints, each its own DOF.

    Finger bases (knuckles) at (19.05, +-33.0) mm and the thumb at (-38.11, 0) mm, in
    the plane of the palm's contact surface, which is 74.5 mm above the palm base
    (mounting flange), so the flange is at z = -74.5 mm. Rotation 0: fingers 1 and 2
    oppose the thumb; 60 deg: three fingers at 120 deg; 90 deg: fingers 1 and 2
    opposed. Flexion -90..+90 deg, positive toward the palm axis.
    """
    w, t = 28 * MM, 24 * MM
    l_knuckle, l_prox, l_dist = 16.5 * MM, 86.5 * MM, 68.5 * MM
    palm_h = 74.5 * MM
    links = [LinkSpec("palm", 1.2, [Box((113 * MM, 122 * MM, palm_h), (0, 0, -palm_h / 2))], "0.5 0.5 0.55 1")]
    joints: list[JointSpec] = []
    # Schunk SDH-2 data: proximal 2.1 N*m, distal 1.4 N*m, about 210 deg/s per joint.
    v = 210 * DEG
    fingers = [  # finger, base xy, knuckle yaw (local +x = inward at rotation 0), rotation axis sign
        ("f1", (19.05 * MM, 33.0 * MM), 180 * DEG, 1.0),
        ("f2", (19.05 * MM, -33.0 * MM), 180 * DEG, -1.0),
        ("f3", (-38.11 * MM, 0.0), 0.0, 0.0),
    ]
    for f, xy, yaw, sign in fingers:
        base = f"sdh_{f}_base"
        links.append(LinkSpec(base, 0.07, [Cylinder(14 * MM, l_knuckle, (0, 0, l_knuckle / 2))], "0.3 0.3 0.3 1"))
        if sign:
            joints.append(JointSpec(f"sdh_{f}_rot", "revolute", "palm", base, (xy[0], xy[1], 0.0), (0, 0, yaw),
                                    (0, 0, sign), 0.0, 90 * DEG, 2.1, v))
        else:  # the thumb does not rotate: a fixed base
            joints.append(JointSpec(f"sdh_{f}_fixed", "fixed", "palm", base, (xy[0], xy[1], 0.0), (0, 0, yaw)))
        links.append(LinkSpec(f"sdh_{f}_prox", 0.14, [Box((t, w, l_prox), (0, 0, l_prox / 2))]))
        links.append(LinkSpec(f"sdh_{f}_dist", 0.04, [Box((t, w, l_dist), (0, 0, l_dist / 2))]))
        joints.append(JointSpec(f"sdh_{f}_prox_j", "revolute", base, f"sdh_{f}_prox", (0, 0, l_knuckle), (0, 0, 0),
                                (0, 1, 0), -90 * DEG, 90 * DEG, 2.1, v))
        joints.append(JointSpec(f"sdh_{f}_dist_j", "revolute", f"sdh_{f}_prox", f"sdh_{f}_dist", (0, 0, l_prox),
                                (0, 0, 0), (0, 1, 0), -90 * DEG, 90 * DEG, 1.4, v))
    return links, joints


# --------------------------------------------------------------------------- parallel jaw


def parallel_jaw() -> tuple[list[LinkSpec], list[JointSpec]]:
    """Parallel jaw (Franka-like): two prismatic fingers 0-40 mm each, coupled.

    The joint value is each finger's opening: 0 = pads touching at x = 0, 40 mm = an
    80 mm gap; closing is *decreasing* q. The left finger mimics the right one.
    Pads 20 mm wide (y) and 20 mm long (z) at the finger ends.
    """
    palm_h = 60 * MM
    links = [LinkSpec("palm", 0.6, [Box((204 * MM, 60 * MM, palm_h), (0, 0, -palm_h / 2))], "0.9 0.9 0.9 1")]
    joints: list[JointSpec] = []
    stem_t, pad_t = 8 * MM, 10 * MM
    for side, sign in (("right", 1.0), ("left", -1.0)):
        # Link frame at the pad's inner face, at the palm surface; the finger extends
        # outward (away from the gap) and up the approach axis.
        # The stem is set back 2 mm from the pad face so that the pads make the contacts.
        shapes = [Box((stem_t, 20 * MM, 34 * MM), (sign * (pad_t - stem_t / 2), 0, 17 * MM)),
                  Box((pad_t, 20 * MM, 20 * MM), (sign * pad_t / 2, 0, 44 * MM))]
        links.append(LinkSpec(f"pj_finger_{side}", 0.05, shapes))
        # Franka hand: 70 N continuous grasping force, 0.05 m/s per finger.
        joints.append(JointSpec(f"pj_j_{side}", "prismatic", "palm", f"pj_finger_{side}", (0, 0, 0), (0, 0, 0),
                                (sign, 0, 0), 0.0, 40 * MM, 70.0, 0.05,
                                mimic=("pj_j_right", 1.0, 0.0) if side == "left" else None))
    return links, joints


BUILDERS = {
    "barrett": (barrett, "Barrett BH8-280 from docs/hands.md."),
    "sdh": (sdh, "Schunk SDH from docs/hands.md."),
    "parallel_jaw": (parallel_jaw, "Franka-like parallel jaw from docs/hands.md."),
}


def build_urdf(hand: str) -> str:
    """URDF text of a bundled hand (``barrett``, ``sdh`` or ``parallel_jaw``)."""
    builder, source = BUILDERS[hand]
    links, joints = builder()
    return urdf_text(hand, links, joints, source)


def write_hands(outdir: str | Path) -> list[Path]:
    """Write ``outdir/{hand}/hand.urdf`` for every bundled hand; returns the paths."""
    paths = []
    for hand in BUILDERS:
        path = Path(outdir) / hand / "hand.urdf"
        write_text(build_urdf(hand), path)
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    outdir = argv[0] if argv else "config/hands"
    for path in write_hands(outdir):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
