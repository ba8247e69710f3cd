"""Headless grasp renders: the hand and the object show, in the category's colour."""

from __future__ import annotations

import colorsys
from pathlib import Path

import numpy as np
import pandas as pd
import pybullet as p
import pytest
import trimesh
from PIL import Image
from scipy.spatial.transform import Rotation

from graspqm import grasp_figures as gf
from graspqm import render as rd
from graspqm.hands import load_hand
from graspqm.kinematics import fk
from graspqm.labels import CATEGORIES
from graspqm.palette import CATEGORY_COLOURS, hex_to_rgb
from graspqm.stages.report import run_render_grasps

HANDS_DIR = Path(__file__).resolve().parents[2] / "config" / "hands"
SIZE = 160


@pytest.fixture(scope="module")
def hand():
    return load_hand(HANDS_DIR / "barrett" / "hand.yaml")


@pytest.fixture(scope="module")
def box():
    """A 6 x 6 x 12 cm box standing on z = 0 (object frame)."""
    m = trimesh.creation.box(extents=(0.06, 0.06, 0.12))
    m.apply_translation((0, 0, 0.06))
    return m


def side_grasp(hand) -> tuple[np.ndarray, np.ndarray]:
    """Palm 1 cm off the box's +x face, approaching along -x; fingers half closed."""
    T = rd.pose_matrix((0.04, 0.0, 0.06), Rotation.from_euler("y", -90, degrees=True).as_quat())
    lo, hi = hand.limits.T
    return T, lo + 0.4 * (hi - lo)


def candidate_row(hand, k: int, obj: str = "box") -> dict:
    T, q = side_grasp(hand)
    pos, quat = T[:3, 3], Rotation.from_matrix(T[:3, :3]).as_quat()
    lo = hand.limits[:, 0]
    return dict(grasp_id=f"{hand.name}:{obj}:{k:05d}", candidate=k, hand=hand.name, object=obj,
                px=pos[0], py=pos[1], pz=pos[2], qx=quat[0], qy=quat[1], qz=quat[2], qw=quat[3],
                standoff=0.08, q_open=lo.tolist(), q_final=q.tolist(), feasible=[False, True], n_feasible=1)


def hue(rgb) -> float:
    r, g, b = (np.asarray(rgb, dtype=float) / 255).tolist()
    return colorsys.rgb_to_hsv(r, g, b)[0] * 360


def hue_distance(a: float, b: float) -> float:
    d = abs(a - b) % 360
    return min(d, 360 - d)


def differs(rgb: np.ndarray) -> np.ndarray:
    return np.any(rgb != np.asarray(rd.BACKGROUND_RGB, dtype=np.uint8), axis=-1)


# ------------------------------------------------------------------ renders


def test_grasp_render_shows_the_hand_and_the_object(hand, box):
    T, q = side_grasp(hand)
    cam = rd.grasp_camera(hand, box, T, q)
    with rd.GraspScene(hand, box) as scene:
        scene.set_object_pose(None)
        scene.set_hand(None)
        empty = scene.render(cam, SIZE, SIZE)
        assert not differs(empty.rgb).any(), "an empty world renders as plain background"

        scene.set_object_pose(np.eye(4))
        alone = scene.render(cam, SIZE, SIZE)
        obj_mask = differs(alone.rgb)
        assert obj_mask.mean() > 0.03, "the object covers part of the image"
        assert (alone.mask(scene.object) == obj_mask).mean() > 0.99  # colour and segmentation agree

        both = rd.render_grasp(scene, T, q, "robust", camera=cam, size=SIZE)
        assert differs(both.rgb)[obj_mask].all(), "under the object's projection nothing is background"
        hand_px = both.mask(scene.hand)
        assert hand_px.sum() > 0.02 * SIZE * SIZE, "the hand shows"
        assert (hand_px & ~obj_mask).sum() > 0, "the hand shows beyond the object's outline"
        assert both.mask(scene.object).sum() > 0.2 * obj_mask.sum(), "the hand does not hide the object"
        changed = np.any(both.rgb != alone.rgb, axis=-1)
        assert (changed == (hand_px | (both.mask(scene.object) != alone.mask(scene.object)))).mean() > 0.99


@pytest.mark.parametrize("category", CATEGORIES)
def test_render_colour_matches_the_category(hand, box, category):
    T, q = side_grasp(hand)
    with rd.GraspScene(hand, box) as scene:
        img = rd.render_grasp(scene, T, q, category, size=SIZE)
        hand_rgb = img.rgb[img.mask(scene.hand)].mean(axis=0)
        obj_rgb = img.rgb[img.mask(scene.object)].astype(float)
    dist = {c: hue_distance(hue(hand_rgb), hue(hex_to_rgb(CATEGORY_COLOURS[c]))) for c in CATEGORIES}
    assert min(dist, key=dist.get) == category
    assert dist[category] < 12
    # the object stays grey: its channels differ little
    assert np.abs(obj_rgb.max(axis=1) - obj_rgb.min(axis=1)).mean() < 12


def test_unknown_category_is_refused():
    with pytest.raises(ValueError, match="unknown category"):
        rd.category_rgba("lucky")


def test_hand_links_sit_where_forward_kinematics_puts_them(hand, box):
    T, q = side_grasp(hand)
    frames = fk(hand, q[None])
    with rd.GraspScene(hand, box) as scene:
        scene.set_hand(T, q)
        for j in range(p.getNumJoints(scene.hand, physicsClientId=scene.client)):
            link = p.getJointInfo(scene.hand, j, physicsClientId=scene.client)[12].decode()
            st = p.getLinkState(scene.hand, j, computeForwardKinematics=True, physicsClientId=scene.client)
            want = T @ frames[link][0]
            np.testing.assert_allclose(st[4], want[:3, 3], atol=1e-6, err_msg=link)
            np.testing.assert_allclose(Rotation.from_quat(st[5]).as_matrix(), want[:3, :3], atol=1e-6)


def test_wrong_number_of_joint_values_is_refused(hand, box):
    T, q = side_grasp(hand)
    with rd.GraspScene(hand, box) as scene, pytest.raises(ValueError, match="joints"):
        scene.set_hand(T, q[:-1])


def test_fitted_camera_sees_every_point(hand, box):
    T, q = side_grasp(hand)
    pts = np.concatenate([box.vertices, rd.hand_points(hand, T, q)])
    cam = rd.grasp_camera(hand, box, T, q)
    view, proj = cam.matrices(SIZE, SIZE)
    V, P = np.array(view).reshape(4, 4).T, np.array(proj).reshape(4, 4).T  # pybullet: column-major
    clip = (P @ V @ np.c_[pts, np.ones(len(pts))].T).T
    ndc = clip[:, :3] / clip[:, 3:]
    assert np.abs(ndc[:, :2]).max() < 1.0
    assert (np.abs(ndc[:, 2]) < 1.0).all()  # between the near and far planes


def test_candidate_pose_reads_position_and_quaternion(hand):
    row = candidate_row(hand, 0)
    T = rd.candidate_pose(row)
    np.testing.assert_allclose(T[:3, 3], (0.04, 0.0, 0.06))
    np.testing.assert_allclose(T[:3, :3] @ [0, 0, 1], (-1, 0, 0), atol=1e-12)  # approach along -x
    with pytest.raises(ValueError, match="qw"):
        rd.candidate_pose({k: v for k, v in row.items() if k != "qw"})


# ------------------------------------------------------------------ executions


def test_frame_recorder_renders_any_client(hand, box, tmp_path):
    T, q = side_grasp(hand)
    cam = rd.Camera.orbit((0, 0, 0.06), 0.5)
    rec = rd.FrameRecorder(cam, 96, 96)
    with rd.GraspScene(hand, box) as scene:
        scene.set_object_pose(np.eye(4))
        scene.set_hand(T, q)
        rec.capture(scene.client, "close")
        scene.set_hand(None)
        rec.capture(scene.client, "hold")
    assert np.any(rec.frames[0] != rec.frames[1])
    paths = rec.save(tmp_path / "rec", tmp_path / "rec.gif")
    assert len(paths) == 2 and (tmp_path / "rec.gif").is_file()


# ------------------------------------------------------------------ examples


def candidates_and_dataset(hand, n: int = 9, obj: str = "box"):
    cands = pd.DataFrame([candidate_row(hand, k, obj) for k in range(n)])
    ds = pd.DataFrame([dict(grasp_id=g, hand=hand.name, object=obj, trial=t, category=CATEGORIES[k % 3],
                            binary="stable") for k, g in enumerate(cands["grasp_id"]) for t in range(2)])
    return cands, ds


def test_pick_examples_takes_n_per_category_reproducibly(hand):
    cands, ds = candidates_and_dataset(hand, n=9)
    cats = gf.cluster_categories(ds)
    a = gf.pick_examples(cands, cats, 2, seed=3)
    b = gf.pick_examples(cands, cats, 2, seed=3)
    assert a["grasp_id"].tolist() == b["grasp_id"].tolist()
    assert a["category"].value_counts().to_dict() == {"robust": 2, "fragile": 2, "futile": 2}
    assert all(cats[g] == c for g, c in zip(a["grasp_id"], a["category"]))
    only = gf.pick_examples(cands, cats[cats == "futile"], 5)
    assert set(only["category"]) == {"futile"} and len(only) == 3


@pytest.fixture(scope="module")
def stage_files(hand, box, tmp_path_factory):
    """A prepared object folder, a candidates table and a dataset, as the stages write them."""
    from graspqm.stages.objects import run_prepare_object

    tmp = tmp_path_factory.mktemp("stage")
    box.export(tmp / "box.obj")
    obj_dir = tmp / "results" / "objects" / "box"
    run_prepare_object(tmp / "box.obj", obj_dir, name="box", max_stable_poses=2)
    cands, ds = candidates_and_dataset(hand, n=6)
    cands.to_parquet(tmp / "candidates.parquet")
    ds.to_parquet(tmp / "dataset.parquet")
    return obj_dir, tmp / "candidates.parquet", tmp / "dataset.parquet"


def test_hand_examples_and_contact_sheet_from_stage_files(stage_files, tmp_path):
    obj_dir, cands_file, ds_file = stage_files
    out = tmp_path / "figures" / "grasps" / "barrett"
    sheet = tmp_path / "figures" / "grasps" / "barrett_contact_sheet.png"
    index = run_render_grasps(HANDS_DIR / "barrett" / "hand.yaml", [cands_file],
                                    [obj_dir / "properties.json"], [ds_file], out, sheet,
                                    n_per_category=1, size=SIZE, gif=tmp_path / "readme.gif",
                                    frames_dir=tmp_path / "readme_frames")
    assert sorted(index["category"]) == sorted(CATEGORIES)
    assert sorted(q.name for q in out.iterdir()) == sorted([Path(q).name for q in index["path"]] + ["index.csv"])
    for q in index["path"]:
        img = np.asarray(Image.open(q).convert("RGB"))
        assert differs(img).mean() > 0.03
    sheet_img = np.asarray(Image.open(sheet).convert("RGB"))
    assert sheet_img.std() > 5
    # every category's colour is on the sheet (the frames and the legend)
    for c in CATEGORIES:
        rgb = np.array(hex_to_rgb(CATEGORY_COLOURS[c]))
        assert (np.abs(sheet_img.astype(int) - rgb).sum(axis=-1) < 20).sum() > 50, c
    with Image.open(tmp_path / "readme.gif") as gif:
        # PIL merges identical consecutive frames (the hold) into one longer frame
        assert 4 < gif.n_frames <= len(list((tmp_path / "readme_frames").glob("frame_*.png")))


def test_render_grasps_script_writes_its_outputs(stage_files, tmp_path):
    import runpy

    from snakemake.iocontainers import Namedlist

    obj_dir, cands_file, ds_file = stage_files
    sm = type("Snakemake", (), {})()
    sm.input = Namedlist(fromdict={"sidecar": str(HANDS_DIR / "barrett" / "hand.yaml"),
                                   "candidates": [str(cands_file)], "objects": [str(obj_dir / "properties.json")],
                                   "meshes": [str(obj_dir / "mesh.obj")], "convex": [str(obj_dir / "convex_parts.obj")],
                                   "datasets": [str(ds_file)]})
    sm.output = Namedlist(fromdict={"examples": str(tmp_path / "ex"), "sheet": str(tmp_path / "sheet.png")})
    sm.params = Namedlist(fromdict={"n_per_category": 1, "seed": 0, "size": 96})
    sm.log = Namedlist([str(tmp_path / "log.txt")])
    script = Path(__file__).resolve().parents[2] / "workflow" / "scripts" / "render_grasps.py"
    runpy.run_path(str(script), init_globals={"snakemake": sm})
    assert len(list((tmp_path / "ex").glob("*.png"))) == 3
    assert (tmp_path / "sheet.png").is_file()
    assert "rendering 3 examples over 1 objects" in (tmp_path / "log.txt").read_text()
