"""Headless pictures of grasps: example candidates on their objects, and execution frames.

Everything here renders with pybullet's CPU renderer (``ER_TINY_RENDERER``) in a
``DIRECT`` client, so it runs on a machine without a display or a GPU. The choice
over a trimesh scene: trimesh's own viewer needs pyglet and an OpenGL context, so a
trimesh route means writing (or installing) a software rasteriser; pybullet already
has one, reads the hand's URDF with its visual geometry and joint values as they are,
and is the engine of the simulation stage, whose worlds :func:`render_client` can
render directly at chosen steps.

Colours follow the report: Robust green, Fragile amber, Futile red
(:data:`graspqm.report.CATEGORY_COLOURS`); the hand carries the colour, the object
is light grey.

Frames: a candidate's palm pose (``px py pz qx qy qz qw``) is in the object frame;
candidate renders put the object frame at the world origin. Execution frames are in
the table frame (z up, table at z = 0), the object resting in one stable pose.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Mapping, Sequence

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from .errors import InputError
from .hands import load_hand
from .io import atomic_path, read_parquet
from .kinematics import fk
from .objects import ObjectFiles, load_object
from .report import CATEGORIES, CATEGORY_COLOURS, hex_to_rgb, save_figure, style
from .rng import stream
from .simulation import Protocol, World
from .simulation.execute import Trial, execute

log = logging.getLogger(__name__)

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
            self.hand = p.loadURDF(str(hand.urdf_path), useFixedBase=True, physicsClientId=c)
            joints = {}
            for j in range(p.getNumJoints(self.hand, physicsClientId=c)):
                info = p.getJointInfo(self.hand, j, physicsClientId=c)
                joints[info[1].decode()] = j
            missing = [n for n in hand.joint_names if n not in joints]
            if missing:
                raise InputError(hand.urdf_path, f"joints {missing} not found by pybullet", key="joints")
            self.joint_ids = [joints[n] for n in hand.joint_names]
            self.hand_links = [-1] + list(range(p.getNumJoints(self.hand, physicsClientId=c)))
            # The URDF's root is the pybullet base; its frame in the palm frame is fixed
            # (the palm is moved by no joint), so the palm pose gives the base pose.
            root = p.getBodyInfo(self.hand, physicsClientId=c)[0].decode()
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


# ----------------------------------------------------------------------------- examples


def cluster_categories(dataset: pd.DataFrame, source: str = "dataset") -> pd.Series:
    """One category per grasp: ``grasp_id`` -> robust/fragile/futile, from a per-execution dataset."""
    for col in ("grasp_id", "category"):
        if col not in dataset.columns:
            raise InputError(source, f"missing column {col!r}; have {list(dataset.columns)}", key=col)
    per = dataset.drop_duplicates("grasp_id").set_index("grasp_id")["category"].astype(str)
    return per


def pick_examples(candidates: pd.DataFrame, categories: pd.Series, n_per_category: int, seed: int = 0) -> pd.DataFrame:
    """Up to ``n_per_category`` candidates of each category for every object, chosen at random (seeded).

    Parameters
    ----------
    candidates : DataFrame
        Candidates rows (``grasp_id``, ``object``, the palm pose, ``q_final``).
    categories : Series
        ``grasp_id`` -> category (:func:`cluster_categories`).
    n_per_category : int
    seed : int

    Returns
    -------
    DataFrame
        The chosen candidates with a ``category`` column, ordered by object, then
        category (robust, fragile, futile), then grasp id.
    """
    for col in ("grasp_id", "object", "q_final", *POSE_COLUMNS):
        if col not in candidates.columns:
            raise InputError("candidates", f"missing column {col!r}; have {list(candidates.columns)}", key=col)
    df = candidates.merge(categories.rename("category"), left_on="grasp_id", right_index=True, how="inner")
    out = []
    for obj in sorted(df["object"].unique()):
        for cat in CATEGORIES:
            sub = df[(df["object"] == obj) & (df["category"] == cat)].sort_values("grasp_id")
            if sub.empty:
                continue
            rng = stream(seed, "render", obj, cat)
            take = rng.choice(len(sub), size=min(n_per_category, len(sub)), replace=False)
            out.append(sub.iloc[np.sort(take)])
    if not out:
        return df.iloc[:0]
    return pd.concat(out, ignore_index=True)


def render_examples(hand, objects: Mapping[str, object], examples: pd.DataFrame, out_dir: str | os.PathLike,
                    size: int = 320) -> pd.DataFrame:
    """Render each chosen example to ``out_dir/{object}__{category}__{candidate}.png``.

    Parameters
    ----------
    hand : graspqm.hands.HandModel
    objects : mapping of str to trimesh.Trimesh
        Object name -> mesh in the object frame.
    examples : DataFrame
        :func:`pick_examples` output.
    out_dir : path
    size : int
        Square image side, pixels.

    Returns
    -------
    DataFrame
        ``grasp_id, object, category, path`` per image.
    """
    out_dir = Path(out_dir)
    rows = []
    for obj, group in examples.groupby("object", sort=True):
        if obj not in objects:
            raise InputError(None, f"no mesh given for object {obj!r} (have {sorted(objects)})", key="objects")
        mesh = objects[obj]
        with contextlib.closing(GraspScene(hand, mesh)) as scene:
            for _, row in group.iterrows():
                palm = candidate_pose(row)
                q = np.asarray(row["q_final"], dtype=float)
                img = render_grasp(scene, palm, q, row["category"], size=size)
                name = f"{obj}__{row['category']}__{str(row['grasp_id']).rsplit(':', 1)[-1]}.png"
                rows.append(dict(grasp_id=row["grasp_id"], object=obj, category=row["category"],
                                 path=str(save_png(img.rgb, out_dir / name))))
    return pd.DataFrame(rows, columns=["grasp_id", "object", "category", "path"])


def contact_sheet(index: pd.DataFrame, path: str | os.PathLike, title: str = "") -> Path:
    """One figure of every rendered example: a row per object, a column per image, framed in its category's colour.

    Parameters
    ----------
    index : DataFrame
        ``object, category, path`` (and ``grasp_id``) per image, as :func:`render_examples` returns.
    path : path of the PNG to write
    title : str
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch
    from PIL import Image

    if index.empty:
        raise InputError(None, "no rendered examples to put on a contact sheet", key="examples")
    objs = sorted(index["object"].unique())
    ncol = int(index.groupby("object").size().max())
    with style():
        fig = Figure(figsize=(1.9 * ncol + 0.6, 2.3 * len(objs) + 0.8), dpi=110)  # room for each title
        axes = np.atleast_2d(fig.subplots(len(objs), ncol, squeeze=False))
        for i, obj in enumerate(objs):
            sub = index[index["object"] == obj].reset_index(drop=True)
            for j in range(ncol):
                ax = axes[i, j]
                ax.set_xticks([])
                ax.set_yticks([])
                if j >= len(sub):
                    ax.set_axis_off()
                    continue
                r = sub.iloc[j]
                ax.imshow(np.asarray(Image.open(r["path"]).convert("RGB")))
                ax.grid(False)
                for s in ax.spines.values():
                    s.set_visible(True)
                    s.set_edgecolor(CATEGORY_COLOURS[r["category"]])
                    s.set_linewidth(3)
                ax.set_title(f"{r['category']} #{str(r.get('grasp_id', '')).rsplit(':', 1)[-1]}", fontsize=7)
                if j == 0:
                    ax.set_ylabel(obj, fontsize=8)
        fig.legend(handles=[Patch(color=CATEGORY_COLOURS[c], label=c.capitalize()) for c in CATEGORIES],
                   loc="lower center", ncol=3, frameon=False)
        height = fig.get_figheight()
        if title:
            fig.suptitle(title, y=1.0 - 0.08 / height)
        # tight_layout ignores the suptitle: keep about 0.4 in free for it at the top
        fig.tight_layout(rect=(0, 0.05, 1, 1.0 - (0.4 / height if title else 0.0)))
        return save_figure(fig, path)


@contextlib.contextmanager
def _atomic_dir(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; it replaces ``path`` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        yield tmp
        if path.exists():
            shutil.rmtree(path)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)


@contextlib.contextmanager
def _scratch_dir() -> Iterator[Path]:
    with tempfile.TemporaryDirectory() as d:
        yield Path(d)


def render_hand_examples(hand_sidecar: str | os.PathLike, candidates: Sequence[str | os.PathLike],
                         objects: Sequence[str | os.PathLike | ObjectFiles], datasets: Sequence[str | os.PathLike],
                         out_dir: str | os.PathLike, sheet: str | os.PathLike | None = None,
                         n_per_category: int = 2, seed: int = 0, size: int = 320,
                         gif: str | os.PathLike | None = None, frames_dir: str | os.PathLike | None = None,
                         lift_height: float = 0.15) -> pd.DataFrame:
    """Render a few Robust, Fragile and Futile candidates per object of one hand, and their contact sheet.

    Optionally also the nominal execution of one Robust candidate (on the first object
    that has one) as frames and an animated GIF (:func:`execution_example`).

    Parameters
    ----------
    hand_sidecar : path of the hand's ``hand.yaml``
    candidates : paths of ``results/{hand}/{object}/candidates.parquet``
    objects : each object's files (:class:`graspqm.objects.ObjectFiles`, as the workflow passes its
        declared inputs), or the path of ``results/objects/{object}/`` or of a file in it (all three
        files read from that folder); the folder name of ``properties.json`` is the object's name
    datasets : paths of datasets giving each grasp's category (rows of other hands are ignored)
    out_dir : folder the PNGs go to (replaced as a whole, atomically)
    sheet : path of the contact sheet PNG, or None
    n_per_category, seed, size
        Examples per object and category; selection seed; image side in pixels.
    gif, frames_dir : path or None
        The execution's animated GIF and the folder of its PNG frames (replaced as a whole).
    lift_height : float
        m, for the execution.

    Returns
    -------
    DataFrame
        ``grasp_id, object, category, path`` per image (also written as ``index.csv`` in ``out_dir``).
    """
    hand = load_hand(hand_sidecar)
    cands = pd.concat([read_parquet(p) for p in candidates], ignore_index=True) if candidates else pd.DataFrame()
    if "hand" in cands.columns:
        cands = cands[cands["hand"] == hand.name]
    ds = pd.concat([read_parquet(p, columns=None) for p in datasets], ignore_index=True)
    if "hand" in ds.columns:
        ds = ds[ds["hand"] == hand.name]
    examples = pick_examples(cands, cluster_categories(ds, ", ".join(map(str, datasets))), n_per_category, seed)
    wanted = set(examples["object"])
    meshes = {}
    models = {}
    for o in objects:
        files = o if isinstance(o, ObjectFiles) else ObjectFiles.in_folder(_object_folder(o))
        name = files.folder_name
        if name in wanted or (gif is not None and name not in models):
            models[name] = load_object(files)
    meshes = {k: m.mesh for k, m in models.items() if k in wanted}
    log.info("%s: rendering %d examples over %d objects", hand.name, len(examples), len(wanted))
    with _atomic_dir(out_dir) as tmp:
        index = render_examples(hand, meshes, examples, tmp, size=size)
        final = index.assign(path=[str(Path(out_dir) / Path(p).name) for p in index["path"]])
        final.to_csv(tmp / "index.csv", index=False)
        if sheet is not None and not index.empty:
            contact_sheet(index, sheet, title=f"{hand.name}: example candidates by category")
    for cat in CATEGORIES:
        log.info("%s: %d %s examples", hand.name, int((final["category"] == cat).sum()), cat)
    if gif is not None or frames_dir is not None:
        cats = cluster_categories(ds)
        robust = examples[examples["category"] == "robust"]
        name = robust["object"].iloc[0] if len(robust) else (sorted(models)[0] if models else None)
        if name is None or name not in models:
            raise InputError(None, f"no object folder given for the execution of {hand.name}", key="objects")
        # one real pybullet execution (nominal pose, first weight variant), recorded frame by frame;
        # frames nobody asked for go to a scratch folder that is removed
        with _atomic_dir(frames_dir) if frames_dir is not None else _scratch_dir() as tmp:
            physics_frames(hand, models[name], cands[cands["object"] == name], cats, tmp, gif,
                           protocol={"lift_height": lift_height}, every_steps=36, size=max(size, 360), seed=seed)
    return final


# ----------------------------------------------------------------------------- executions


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


def execution_example(hand, obj, candidates: pd.DataFrame, categories: pd.Series | None = None,
                      category: str = "robust", seed: int = 0) -> pd.Series:
    """Choose a candidate to show executing.

    The candidate is a seeded choice among those of ``category`` (any category when
    there is none, or no ``categories``), preferring candidates feasible in some stable
    pose; the object rests in the first pose where the candidate is feasible.

    Parameters
    ----------
    hand : graspqm.hands.HandModel
    obj : graspqm.objects.ObjectModel
    candidates : DataFrame
        The object's candidates.
    categories : Series, optional
        ``grasp_id`` -> category.
    category, seed
        Wanted category, selection seed.

    Returns
    -------
    Series
        The candidate (with ``category`` when known).
    """
    if candidates.empty:
        raise InputError("candidates", f"no candidates of {obj.name} to show", key="rows")
    pool = candidates
    if "n_feasible" in pool.columns and (pool["n_feasible"] > 0).any():
        pool = pool[pool["n_feasible"] > 0]
    chosen = pool.iloc[:0]
    if categories is not None:
        chosen = pick_examples(pool, categories[categories == category], 1, seed)
        if chosen.empty:
            chosen = pick_examples(pool, categories, 1, seed)
    row = chosen.iloc[0] if not chosen.empty else pool.sort_values("grasp_id").iloc[0]
    poses = {int(sp.id): sp for sp in obj.properties.stable_poses}
    pose_id = min(poses)
    feas = row.get("feasible") if "feasible" in row.index else None
    if feas is not None and len(feas):
        ids = [int(k) for k in np.flatnonzero(np.asarray(feas, dtype=bool)) if int(k) in poses]
        pose_id = ids[0] if ids else pose_id
    log.info("%s: execution frames of %s (%s) on %s in stable pose %d", hand.name, row["grasp_id"],
             row.get("category", "uncategorised"), obj.name, pose_id)
    for col in ("standoff", "q_open", "q_final"):
        if col not in row:
            raise InputError("candidates", f"missing column {col!r}", key=col)
    return row


def _object_folder(path: str | os.PathLike) -> Path:
    """A stage folder ``results/objects/{object}/`` from itself or from a file in it."""
    p = Path(path)
    return p if p.is_dir() else p.parent


def physics_frames(hand, obj, cands: pd.DataFrame, cats: pd.Series | None, out_dir, gif, *, category="robust",
                   variant: str | None = None, protocol: Mapping | None = None, every_steps: int = 24,
                   size: int = 320, seed: int = 0) -> tuple[dict, list[Path]]:
    """Frames and a GIF of one real pybullet execution (nominal, no pose noise) of a candidate.

    The candidate is chosen as in :func:`execution_example`; the world is the
    simulation's own (:class:`graspqm.simulation.World`), observed every ``every_steps``
    physics steps (24 = 0.1 s at 240 Hz) through ``World.observer``; a render-only
    :class:`GraspScene` mirrors its object, palm and joints. Returns the execution's
    outcome row and the written files.
    """
    import pybullet as p

    cand = execution_example(hand, obj, cands, cats, category=category, seed=seed)
    feasible = [k for k, f in enumerate(cand["feasible"]) if f] or [0]
    variant = variant or next(iter(obj.properties.variants))
    pr = Protocol.from_dict(dict(protocol or {}))
    def pose(pos, orn) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = np.asarray(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        T[:3, 3] = pos
        return T

    # The simulation's world stays untouched (a body added after its saveState would break
    # restoreState); a second, render-only scene mirrors its object, palm and joints.
    with World(obj, hand, pr, [variant]) as world, GraspScene(hand, obj.mesh, table=True) as scene:
        rest = world.rest(feasible[0], variant)
        target = np.asarray(rest.com_pos) + np.array([0.0, 0.0, 0.08])
        rec = FrameRecorder(Camera.orbit(target, 0.75, yaw_deg=35.0, pitch_deg=-20.0), size, size)
        c = world.client

        last = [-every_steps]

        def observe(w) -> None:
            if w.n_steps - last[0] < every_steps:  # steps come in chunks: capture once per interval
                return
            last[0] = w.n_steps
            pos, orn = p.getBasePositionAndOrientation(w.body, physicsClientId=c)
            scene.set_object_pose(pose(*p.multiplyTransforms(pos, orn, *w.mesh_in_com)))
            scene.set_hand(pose(*w.palm_pose()), w.joint_states()[0])
            rec.capture(scene.client, w.phase)

        world.observer = observe
        trial = Trial(np.array([cand.px, cand.py, cand.pz]), np.array([cand.qx, cand.qy, cand.qz, cand.qw]),
                      float(cand.standoff), np.asarray(cand.q_open, dtype=float), int(feasible[0]), variant,
                      np.zeros(6), float(obj.properties.variants[variant].friction))
        row = execute(world, trial, pr.lift_height)
        world.observer = None
    files = rec.save(out_dir, gif)
    log.info("recorded %d frames of %s (%s, %s)", len(rec.frames), cand["grasp_id"], row["outcome"],
             row["failure_mode"] or "held")
    return row, files
