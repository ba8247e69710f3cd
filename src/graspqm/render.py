"""Headless pictures of grasps: a hand and an object rendered from any pose, and frames of a running world.

Everything here renders with pybullet's CPU renderer (``ER_TINY_RENDERER``) in a
``DIRECT`` client, so it runs on a machine without a display or a GPU. The choice
over a trimesh scene: trimesh's own viewer needs pyglet and an OpenGL context, so a
trimesh route means writing (or installing) a software rasteriser; pybullet already
has one, reads the hand's URDF with its visual geometry and joint values as they are,
and is the engine of the simulation stage, whose worlds :func:`render_client` can
render directly at chosen steps. The report's grasp pictures made from the stage
files (example candidates, contact sheets, the execution animation) are
:mod:`graspqm.grasp_figures`.

Colours follow the report: Robust green, Fragile amber, Futile red
(:data:`graspqm.palette.CATEGORY_COLOURS`); the hand carries the colour, the object
is light grey.

Frames: a candidate's palm pose (``px py pz qx qy qz qw``) is in the object frame;
candidate renders put the object frame at the world origin. Execution frames are in
the table frame (z up, table at z = 0), the object resting in one stable pose.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from .bullet_hand import load_bullet_hand
from .errors import InputError
from .io import atomic_path
from .kinematics import fk
from .palette import CATEGORY_COLOURS, hex_to_rgb

#: RGBA of the object in every render (light grey, so the hand's colour stands out)
OBJECT_RGBA = (0.78, 0.78, 0.80, 1.0)
#: RGBA of the table in execution frames
TABLE_RGBA = (0.62, 0.52, 0.40, 1.0)
#: pybullet's tiny renderer clears to white
BACKGROUND_RGB = (255, 255, 255)
_FAR = (0.0, 0.0, 1.0e3)  # where hidden bodies go: outside every camera's far plane

POSE_COLUMNS = ("px", "py", "pz", "qx", "qy", "qz", "qw")


# ----------------------------------------------------------------------------- poses


def pose_matrix(pos: Sequence[float], quat: Sequence[float]) -> np.ndarray:
    """(4, 4) float rigid transform from a position (3,) and a quaternion (x, y, z, w)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(np.asarray(quat, dtype=float)).as_matrix()
    T[:3, 3] = np.asarray(pos, dtype=float)
    return T


def _pos_quat(T: np.ndarray) -> tuple[list[float], list[float]]:
    return T[:3, 3].tolist(), Rotation.from_matrix(T[:3, :3]).as_quat().tolist()


def candidate_pose(row: Mapping) -> np.ndarray:
    """(4, 4) palm pose in the object frame from a candidates row (``px py pz qx qy qz qw``)."""
    missing = [c for c in POSE_COLUMNS if c not in row]
    if missing:
        raise InputError("candidates", f"missing column(s) {missing}", key="columns")
    return pose_matrix([row[c] for c in POSE_COLUMNS[:3]], [row[c] for c in POSE_COLUMNS[3:]])


# ----------------------------------------------------------------------------- camera


@dataclass(frozen=True)
class Camera:
    """A pinhole camera for ``getCameraImage``.

    Attributes
    ----------
    eye, target, up : (3,) float
        World positions of the camera and of the point it looks at; ``up`` the
        world direction that appears upwards in the image.
    fov_deg : float
        Vertical field of view, degrees.
    near, far : float
        Clipping distances, m.
    """

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov_deg: float = 35.0
    near: float = 0.01
    far: float = 10.0

    @classmethod
    def fit(cls, points: np.ndarray, direction: Sequence[float], up: Sequence[float] = (0.0, 0.0, 1.0),
            fov_deg: float = 35.0, margin: float = 1.08) -> "Camera":
        """Frame ``points`` (n, 3) seen from ``direction`` (target -> eye), the whole bounding sphere in view."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        if len(pts) == 0:
            raise ValueError("Camera.fit needs at least one point")
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre = (lo + hi) / 2
        radius = max(float(np.linalg.norm(pts - centre, axis=1).max()), 1e-3)
        d = np.asarray(direction, dtype=float)
        d = d / np.linalg.norm(d)
        u = np.asarray(up, dtype=float)
        if abs(np.dot(u, d)) > 0.98 * np.linalg.norm(u):  # looking along 'up': any perpendicular will do
            u = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 1.0, 0.0])
        dist = margin * radius / np.sin(np.radians(fov_deg) / 2)
        eye = centre + dist * d
        return cls(tuple(eye), tuple(centre), tuple(u / np.linalg.norm(u)), fov_deg,
                   near=max(dist - 2 * radius, 1e-3), far=dist + 2 * radius)

    @classmethod
    def orbit(cls, target: Sequence[float], distance: float, yaw_deg: float = 45.0, pitch_deg: float = -25.0,
              fov_deg: float = 35.0) -> "Camera":
        """A camera ``distance`` m from ``target``, yaw about world z and pitch (negative looks down)."""
        yaw, pitch = np.radians(yaw_deg), np.radians(pitch_deg)
        d = np.array([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), -np.sin(pitch)])
        t = np.asarray(target, dtype=float)
        return cls(tuple(t + distance * d), tuple(t), (0.0, 0.0, 1.0), fov_deg,
                   near=max(distance / 100, 1e-3), far=distance * 10)

    def matrices(self, width: int, height: int) -> tuple[list[float], list[float]]:
        import pybullet as p

        view = p.computeViewMatrix(list(self.eye), list(self.target), list(self.up))
        proj = p.computeProjectionMatrixFOV(self.fov_deg, width / height, self.near, self.far)
        return view, proj


@dataclass
class RenderResult:
    """One image: ``rgb`` (h, w, 3) uint8, ``seg`` (h, w) int (pybullet body id, -1 for background)."""

    rgb: np.ndarray
    seg: np.ndarray

    def mask(self, body: int) -> np.ndarray:
        """(h, w) bool: pixels showing ``body``."""
        return self.seg == body


def render_client(client: int, camera: Camera, width: int = 320, height: int = 320,
                  light_direction: Sequence[float] = (0.4, -0.6, 1.0)) -> RenderResult:
    """Render the current world of a pybullet client with the CPU renderer.

    Works on any client, DIRECT included (no display needed): the simulation stage
    can call it at chosen steps. Bodies without a visual shape are drawn from their
    collision shapes.

    Parameters
    ----------
    client : int
        pybullet physics client id.
    camera : Camera
    width, height : int
        Pixels.
    light_direction : (3,) float
        World direction towards the light.
    """
    import pybullet as p

    view, proj = camera.matrices(width, height)
    _, _, rgba, _, seg = p.getCameraImage(
        width, height, view, proj, renderer=p.ER_TINY_RENDERER, shadow=0,
        lightDirection=list(light_direction), lightAmbientCoeff=0.55, lightDiffuseCoeff=0.55,
        lightSpecularCoeff=0.05, physicsClientId=client,
    )
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()
    seg = np.asarray(seg, dtype=np.int64).reshape(height, width)
    return RenderResult(rgb, seg)


def save_png(rgb: np.ndarray, path: str | os.PathLike) -> Path:
    """Write an (h, w, 3) uint8 image as PNG atomically."""
    from PIL import Image

    path = Path(path)
    with atomic_path(path) as tmp:
        Image.fromarray(np.asarray(rgb, dtype=np.uint8)).save(tmp, format="PNG")
    return path


def save_gif(frames: Sequence[np.ndarray], path: str | os.PathLike, duration_ms: int = 120,
             hold_last_ms: int = 800) -> Path:
    """Write frames (each (h, w, 3) uint8) as a looping animated GIF, atomically."""
    from PIL import Image

    if not frames:
        raise ValueError("save_gif needs at least one frame")
    path = Path(path)
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    durations = [duration_ms] * (len(images) - 1) + [hold_last_ms]
    with atomic_path(path) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=durations, loop=0)
    return path


# ----------------------------------------------------------------------------- scene


def hand_points(hand, palm: np.ndarray, q: np.ndarray, per_link: int = 64) -> np.ndarray:
    """Points on the hand's geometry (m, 3) in the world, for camera framing.

    Parameters
    ----------
    hand : graspqm.hands.HandModel
    palm : (g, 4, 4) or (4, 4) float
        Palm poses in the world.
    q : (g, n_q) or (n_q,) float
        Joint values.
    per_link : int
        Vertices kept per link (a regular subsample).
    """
    palm = np.asarray(palm, dtype=float).reshape(-1, 4, 4)
    q = np.asarray(q, dtype=float).reshape(len(palm), -1)
    frames = fk(hand, q)
    out = []
    for link in hand.link_names:
        v = np.asarray(hand.link_meshes(link).vertices)
        if len(v) == 0:
            continue
        v = v[:: max(1, len(v) // per_link)]
        T = palm @ frames[link]  # (g, 4, 4) link in world
        out.append(np.einsum("gij,nj->gni", T[:, :3, :3], v).reshape(-1, 3) + np.repeat(T[:, :3, 3], len(v), 0))
    return np.concatenate(out) if out else np.zeros((0, 3))


class GraspScene:
    """A DIRECT pybullet client holding one hand (its URDF) and, optionally, one object and a table.

    Parameters
    ----------
    hand : graspqm.hands.HandModel
    mesh : trimesh.Trimesh or None
        The object's mesh in the object frame (m); loaded as a visual shape only.
    object_rgba : (4,) float
    table : bool
        Add a table top (a thin box whose top face is z = 0).

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, hand, mesh=None, object_rgba: Sequence[float] = OBJECT_RGBA, table: bool = False):
        import pybullet as p

        self.hand_model = hand
        self.mesh = mesh
        self.client = c = p.connect(p.DIRECT)
        try:
            self.object = -1
            if mesh is not None and len(mesh.faces):
                vs = p.createVisualShape(
                    p.GEOM_MESH, vertices=np.asarray(mesh.vertices, dtype=float).tolist(),
                    indices=np.asarray(mesh.faces, dtype=np.int64).ravel().tolist(),
                    normals=np.asarray(mesh.vertex_normals, dtype=float).tolist(),
                    rgbaColor=list(object_rgba), physicsClientId=c)
                if vs < 0:
                    raise InputError(None, "pybullet could not make a visual shape of the object mesh", key="mesh")
                self.object = p.createMultiBody(0, -1, vs, physicsClientId=c)
            self.table = -1
            if table:
                vs = p.createVisualShape(p.GEOM_BOX, halfExtents=[1.0, 1.0, 0.01], rgbaColor=list(TABLE_RGBA),
                                         physicsClientId=c)
                self.table = p.createMultiBody(0, -1, vs, basePosition=[0, 0, -0.01], physicsClientId=c)
            bh = load_bullet_hand(hand.urdf_path, c, fixed_base=True)
            self.hand = bh.body
            self.joint_ids = bh.joint_ids(hand.joint_names, hand.urdf_path)
            self.hand_links = [-1] + list(range(p.getNumJoints(self.hand, physicsClientId=c)))
            # The URDF's root is the pybullet base; its frame in the palm frame is fixed
            # (the palm is moved by no joint), so the palm pose gives the base pose.
            root = bh.root_link
            self.root_in_palm = fk(hand, np.zeros((1, hand.n_q)))[root][0]
            # pybullet places a base by its inertial frame: keep that offset
            dyn = p.getDynamicsInfo(self.hand, -1, physicsClientId=c)
            self.inertial_in_root = pose_matrix(dyn[3], dyn[4])
        except Exception:
            p.disconnect(c)
            raise

    def __enter__(self) -> "GraspScene":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        import pybullet as p

        if self.client is not None and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = None

    # ----------------------------------------------------------------- state
    def set_object_pose(self, T: np.ndarray | None) -> None:
        """Place the object frame at ``T`` (4, 4) in the world; ``None`` hides it."""
        import pybullet as p

        if self.object < 0:
            return
        pos, quat = (_FAR, (0, 0, 0, 1)) if T is None else _pos_quat(np.asarray(T, dtype=float))
        p.resetBasePositionAndOrientation(self.object, pos, quat, physicsClientId=self.client)

    def set_hand(self, palm: np.ndarray | None, q: Sequence[float] | None = None) -> None:
        """Put the palm frame at ``palm`` (4, 4, world) with joint values ``q`` (n_q,); ``None`` hides the hand."""
        import pybullet as p

        c = self.client
        if palm is None:
            p.resetBasePositionAndOrientation(self.hand, _FAR, (0, 0, 0, 1), physicsClientId=c)
            return
        T = np.asarray(palm, dtype=float) @ self.root_in_palm @ self.inertial_in_root
        p.resetBasePositionAndOrientation(self.hand, *_pos_quat(T), physicsClientId=c)
        if q is not None:
            q = np.asarray(q, dtype=float).ravel()
            if len(q) != len(self.joint_ids):
                raise ValueError(f"{self.hand_model.name}: q has {len(q)} values, the hand {len(self.joint_ids)} "
                                 f"joints ({self.hand_model.joint_names})")
            for j, v in zip(self.joint_ids, q):
                p.resetJointState(self.hand, j, float(v), physicsClientId=c)

    def colour_hand(self, rgba: Sequence[float]) -> None:
        """Paint every link of the hand ``rgba`` (4,) in [0, 1]."""
        import pybullet as p

        for li in self.hand_links:
            p.changeVisualShape(self.hand, li, rgbaColor=list(rgba), physicsClientId=self.client)

    def render(self, camera: Camera, width: int = 320, height: int = 320) -> RenderResult:
        return render_client(self.client, camera, width, height)


def category_rgba(category: str) -> tuple[float, float, float, float]:
    """(4,) float colour of a category (robust, fragile, futile; or stable, unstable)."""
    key = str(category).lower()
    if key not in CATEGORY_COLOURS:
        raise InputError(None, f"unknown category {category!r}; expected one of {sorted(CATEGORY_COLOURS)}",
                         key="category")
    r, g, b = hex_to_rgb(CATEGORY_COLOURS[key])
    return (r / 255, g / 255, b / 255, 1.0)


def grasp_camera(hand, mesh, palm: np.ndarray, q: np.ndarray, fov_deg: float = 35.0) -> Camera:
    """A camera that shows a grasp from the side of the approach, object and hand in view.

    The view direction is mostly along the palm's -y axis (across the fingers'
    closing plane for our hands), tilted a little towards the object and a little along
    the palm's x, so that the fingers and the object both show; the object's z is up.
    """
    pts = np.concatenate([np.asarray(mesh.vertices, dtype=float), hand_points(hand, palm, q)])
    R = np.asarray(palm, dtype=float)[:3, :3]
    direction = R @ np.array([0.3, -1.0, 0.2])
    return Camera.fit(pts, direction, up=(0.0, 0.0, 1.0), fov_deg=fov_deg)


def render_grasp(scene: GraspScene, palm: np.ndarray, q: Sequence[float], category: str,
                 camera: Camera | None = None, size: int = 320) -> RenderResult:
    """Render the hand at ``palm`` (4, 4, object frame) and ``q`` (n_q,) on the object, coloured by ``category``."""
    scene.set_object_pose(np.eye(4))
    scene.set_hand(palm, q)
    scene.colour_hand(category_rgba(category))
    if camera is None:
        camera = grasp_camera(scene.hand_model, scene.mesh, palm, q)
    return scene.render(camera, size, size)


# ----------------------------------------------------------------------------- recording a world


def _caption(rgb: np.ndarray, text: str) -> np.ndarray:
    """Write ``text`` in the top-left corner of an image (PIL's default font)."""
    from PIL import Image, ImageDraw

    if not text:
        return rgb
    im = Image.fromarray(rgb)
    ImageDraw.Draw(im).text((8, 6), text, fill=(30, 30, 30))
    return np.asarray(im)


class FrameRecorder:
    """Collects frames of a running pybullet world; the simulation calls :meth:`capture` at chosen steps.

    Example
    -------
    >>> rec = FrameRecorder(Camera.orbit((0, 0, 0.1), 0.6))      # doctest: +SKIP
    >>> rec.capture(world.client, "approach")                    # doctest: +SKIP
    >>> rec.save("results/figures/execution", "results/figures/execution.gif")  # doctest: +SKIP
    """

    def __init__(self, camera: Camera, width: int = 360, height: int = 360, captions: bool = True):
        self.camera, self.width, self.height, self.captions = camera, width, height, captions
        self.frames: list[np.ndarray] = []
        self.labels: list[str] = []

    def capture(self, client: int, label: str = "") -> np.ndarray:
        """Render the client's current world; returns the (h, w, 3) frame (kept)."""
        rgb = render_client(client, self.camera, self.width, self.height).rgb
        if self.captions:
            rgb = _caption(rgb, label)
        self.frames.append(rgb)
        self.labels.append(label)
        return rgb

    def save(self, out_dir: str | os.PathLike, gif: str | os.PathLike | None = None,
             duration_ms: int = 120) -> list[Path]:
        """Write the frames as PNGs (``frame_000.png``...) and, optionally, an animated GIF."""
        out_dir = Path(out_dir)
        paths = [save_png(f, out_dir / f"frame_{k:03d}.png") for k, f in enumerate(self.frames)]
        if gif is not None and self.frames:
            save_gif(self.frames, gif, duration_ms=duration_ms)
        return paths
