"""Objects stage: mass properties, rho, stable poses, bad meshes, convex parts, files."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest
import trimesh

from graspqm import convex, stable_poses
from graspqm.errors import InputError
from graspqm.objects import ObjectFiles, ObjectProperties, load_mesh, load_object, prepare_object
from graspqm.stages.objects import run_prepare_object
from graspqm.standins import make_standin


def _write(mesh: trimesh.Trimesh, path: Path) -> Path:
    mesh.export(path)
    return path


def _l_shape() -> trimesh.Trimesh:
    """A non-convex L of two boxes (volume 0.72 of its hull): coacd is needed."""
    bar = trimesh.creation.box((0.1, 0.03, 0.03))
    post = trimesh.creation.box((0.03, 0.03, 0.08))
    post.apply_translation([0.035, 0.0, 0.025])
    return trimesh.boolean.union([bar, post], engine="manifold")


# ----------------------------------------------------------------------------------
# mass properties against analytic values


def test_box_mass_centre_and_inertia_equal_analytic_values(tmp_path):
    a, b, c = 0.12, 0.08, 0.04
    box = trimesh.creation.box((a, b, c))
    box.apply_translation([0.01, -0.02, c / 2])
    path = _write(box, tmp_path / "box.obj")  # OBJ: STL would round to float32
    _, props = prepare_object(path, variants={"given_mass": {"mass": 0.5}, "given_density": {"density": 800.0}})

    np.testing.assert_allclose(props.volume, a * b * c, rtol=1e-12)
    np.testing.assert_allclose(props.com, [0.01, -0.02, c / 2], atol=1e-12)
    m = props.variants["given_mass"]
    assert m.mass == pytest.approx(0.5)
    assert m.density == pytest.approx(0.5 / (a * b * c))
    expected = 0.5 / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    np.testing.assert_allclose(m.inertia, expected, rtol=1e-9, atol=1e-15)
    d = props.variants["given_density"]
    assert d.mass == pytest.approx(800.0 * a * b * c)
    np.testing.assert_allclose(d.inertia, expected * d.mass / 0.5, rtol=1e-9, atol=1e-15)
    # principal frame: a proper rotation that rebuilds the tensor, diagonal ascending
    R = m.principal_axes
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R @ np.diag(m.principal_inertia) @ R.T, m.inertia, atol=1e-15)
    np.testing.assert_allclose(m.principal_inertia, np.sort(np.diag(expected)), rtol=1e-9)


def test_cylinder_mass_centre_and_inertia_equal_analytic_values(tmp_path):
    r, h, rho_mat = 0.03, 0.1, 1000.0
    cyl = trimesh.creation.cylinder(radius=r, height=h, sections=256)
    cyl.apply_translation([0.0, 0.0, h / 2])
    path = _write(cyl, tmp_path / "cyl.ply")
    _, props = prepare_object(path, variants={"d": {"density": rho_mat}, "m": {"mass": 0.25}})

    # a 256-gon has 1e-4 less area than the circle
    v = props.variants["d"]
    assert v.mass == pytest.approx(rho_mat * np.pi * r * r * h, rel=2e-4)
    np.testing.assert_allclose(props.com, [0.0, 0.0, h / 2], atol=1e-12)
    m = props.variants["m"].mass
    i_axis, i_side = m * r * r / 2.0, m * (3 * r * r + h * h) / 12.0
    np.testing.assert_allclose(props.variants["m"].inertia, np.diag([i_side, i_side, i_axis]), rtol=3e-4, atol=1e-12)
    np.testing.assert_allclose(v.principal_quat.shape, (4,))


def test_millimetre_mesh_with_scale_equals_the_same_object_in_metres(tmp_path):
    metres = make_standin("camera_015")
    mm = metres.copy()
    mm.apply_scale(1000.0)
    p_m = _write(metres, tmp_path / "camera_m.obj")
    p_mm = _write(mm, tmp_path / "camera_mm.stl")
    variants = {"v": {"density": 700.0}}
    _, a = prepare_object(p_m, variants=variants)
    _, b = prepare_object(p_mm, scale=0.001, variants=variants)

    # STL stores float32: agreement to ~1e-7 relative
    assert b.volume == pytest.approx(a.volume, rel=1e-6)
    np.testing.assert_allclose(b.com, a.com, atol=1e-8)
    assert b.rho == pytest.approx(a.rho, rel=1e-6)
    np.testing.assert_allclose(b.variants["v"].inertia, a.variants["v"].inertia, rtol=1e-6, atol=1e-14)
    np.testing.assert_allclose(b.extents, [0.110, 0.069, 0.080], atol=1e-8)
    assert b.scale == 0.001


def test_rho_of_a_sphere_is_its_radius(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    sphere.apply_translation([0.2, 0.1, 0.05])  # rho is measured from the com, not the origin
    _, props = prepare_object(_write(sphere, tmp_path / "sphere.stl"))
    assert props.rho == pytest.approx(0.05, rel=1e-6)
    np.testing.assert_allclose(props.com, [0.2, 0.1, 0.05], atol=1e-6)


# ----------------------------------------------------------------------------------
# stable poses


def test_box_stable_poses_are_its_three_face_pairs_ordered_by_area(tmp_path):
    ext = np.array([0.12, 0.08, 0.04])
    box = trimesh.creation.box(ext)
    box.apply_translation([0.0, 0.0, ext[2] / 2])
    mesh, props = prepare_object(_write(box, tmp_path / "box.obj"), stable_pose_floor=0.0, max_stable_poses=6)
    poses = props.stable_poses

    assert len(poses) == 6
    assert [p.id for p in poses] == list(range(6))
    assert sum(p.probability for p in poses) == pytest.approx(1.0)
    assert sum(p.raw_probability for p in poses) == pytest.approx(1.0)
    areas = []
    for p in poses:
        R, t = p.transform[:3, :3], p.transform[:3, 3]
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        up = R[2]  # object axis pointing up: one of +-x, +-y, +-z
        axis = int(np.argmax(np.abs(up)))
        assert abs(up[axis]) == pytest.approx(1.0)
        areas.append(np.prod(np.delete(ext, axis)))
        placed = mesh.vertices @ R.T + t
        assert placed[:, 2].min() == pytest.approx(0.0, abs=1e-12)  # resting on the table
        np.testing.assert_allclose((R @ props.com + t)[:2], 0.0, atol=1e-12)  # com above the origin
    for i in (0, 2, 4):  # opposite faces pair up with equal probability
        assert poses[i].probability == pytest.approx(poses[i + 1].probability, rel=1e-9)
        assert areas[i] == pytest.approx(areas[i + 1])
    assert areas[0] > areas[2] > areas[4]
    assert poses[1].probability > poses[2].probability > poses[4].probability


def test_stable_pose_floor_and_cap_drop_unlikely_poses_and_renormalise(tmp_path):
    ext = np.array([0.12, 0.08, 0.04])
    box = trimesh.creation.box(ext)
    path = _write(box, tmp_path / "box.obj")
    _, full = prepare_object(path, stable_pose_floor=0.0, max_stable_poses=6, keep_upright_pose=False)
    _, capped = prepare_object(path, stable_pose_floor=0.0, max_stable_poses=3, keep_upright_pose=False)
    assert len(capped.stable_poses) == 3
    raw = [p.raw_probability for p in full.stable_poses[:3]]
    np.testing.assert_allclose([p.raw_probability for p in capped.stable_poses], raw)
    np.testing.assert_allclose([p.probability for p in capped.stable_poses], np.array(raw) / sum(raw))
    assert capped.stable_pose_coverage == pytest.approx(sum(raw))
    floor = full.stable_poses[3].raw_probability + 1e-6  # between the second and third pair
    _, floored = prepare_object(path, stable_pose_floor=floor, keep_upright_pose=False)
    assert len(floored.stable_poses) == 2


def test_faceted_cylinder_sides_merge_into_one_lying_pose(tmp_path):
    cyl = trimesh.creation.cylinder(radius=0.02, height=0.15, sections=40)
    cyl.apply_translation([0, 0, 0.075])
    _, props = prepare_object(_write(cyl, tmp_path / "cyl.obj"), stable_pose_floor=0.0)
    lying = props.stable_poses[0]
    assert lying.n_facets == 40
    assert abs(lying.transform[2, 2]) == pytest.approx(0.0, abs=1e-9)  # axis horizontal
    assert len(props.stable_poses) == 3  # lying, upright, upside down
    assert any(p.upright for p in props.stable_poses)


# ----------------------------------------------------------------------------------
# bad meshes


@pytest.mark.parametrize(
    "name, content, problem",
    [
        ("empty.obj", "", "empty"),
        ("nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n", "NaN"),
        ("flat.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n", "flat"),
        ("garbage.ply", "this is not a mesh\x00\x01\x02 at all\n", "unreadable"),
        ("garbage.stl", "\x13\x37 definitely not STL", "no faces"),
    ],
)
def test_broken_mesh_raises_input_error_naming_file_and_problem(tmp_path, name, content, problem):
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(InputError) as err:
        load_mesh(path)
    assert name in str(err.value)
    assert problem in str(err.value)


def test_missing_mesh_file_raises_input_error_naming_it(tmp_path):
    with pytest.raises(InputError, match=r"nowhere\.stl: mesh file not found"):
        load_mesh(tmp_path / "nowhere.stl")


def test_tilted_flat_mesh_is_flat_too(tmp_path):
    square = trimesh.Trimesh([[0, 0, 0], [1, 0, 1], [1, 1, 1], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    with pytest.raises(InputError, match="flat"):
        load_mesh(_write(square, tmp_path / "tilted.stl"))


def test_bad_scale_and_bad_variant_name_the_key(tmp_path):
    path = _write(trimesh.creation.box((0.05, 0.05, 0.05)), tmp_path / "box.stl")
    with pytest.raises(InputError, match=r"box\.stl \[scale\]"):
        load_mesh(path, scale=-1.0)
    with pytest.raises(InputError, match=r"box\.stl \[variants\.heavy\]: give exactly one"):
        prepare_object(path, variants={"heavy": {"mass": 1.0, "density": 1000.0}})
    with pytest.raises(InputError, match=r"\[variants\.light\]: mass/density must be a positive"):
        prepare_object(path, variants={"light": {"mass": 0.0}})


def test_mesh_with_small_hole_is_repaired(tmp_path):
    box = trimesh.creation.box((0.1, 0.06, 0.04))
    holed = trimesh.Trimesh(box.vertices, box.faces[2:], process=False)  # one side missing
    assert not holed.is_watertight
    mesh = load_mesh(_write(holed, tmp_path / "holed.ply"))
    flags = mesh.metadata["graspqm"]
    assert flags == {**flags, "watertight": True, "repaired": True, "mass_from_hull": False}
    assert mesh.volume == pytest.approx(0.1 * 0.06 * 0.04)


def test_mesh_with_large_hole_falls_back_to_hull_with_a_warning(tmp_path, caplog):
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.05)
    keep = ~np.any(sphere.faces == 0, axis=1)  # a pentagonal hole: fill_holes leaves it open
    open_sphere = trimesh.Trimesh(sphere.vertices, sphere.faces[keep], process=False)
    path = _write(open_sphere, tmp_path / "open.ply")
    with caplog.at_level(logging.WARNING, logger="graspqm"):
        _, props = prepare_object(path)
    assert any("not watertight" in r.getMessage() and "convex hull" in r.getMessage() for r in caplog.records)
    assert (props.watertight, props.mass_from_hull) == (False, True)
    assert props.volume == pytest.approx(props.hull_volume)
    used = open_sphere.vertices[np.unique(open_sphere.faces)]
    assert props.volume == pytest.approx(trimesh.convex.convex_hull(used).volume, rel=1e-6)  # PLY: float32
    assert props.volume > open_sphere.volume


# ----------------------------------------------------------------------------------
# convex parts


def test_convex_object_uses_its_hull_without_coacd(monkeypatch):
    monkeypatch.setattr(convex, "_run_coacd", lambda *a: pytest.fail("coacd called on a convex mesh"))
    res = convex.convex_decomposition(trimesh.creation.icosphere(subdivisions=2, radius=0.04))
    assert (res.method, len(res.parts), res.from_cache) == ("hull", 1, False)


def test_convex_cache_hit_on_rerun_does_not_call_coacd(tmp_path, monkeypatch):
    calls = []
    real = convex._run_coacd

    def counting(mesh, params):
        calls.append(dict(params))
        return real(mesh, params)

    monkeypatch.setattr(convex, "_run_coacd", counting)
    mesh, cache = _l_shape(), tmp_path / "cache"
    first = convex.convex_decomposition(mesh, {"max_convex_hull": 4}, cache)
    second = convex.convex_decomposition(mesh, {"max_convex_hull": 4}, cache)
    assert len(calls) == 1
    assert (first.from_cache, second.from_cache) == (False, True)
    assert first.cache_key == second.cache_key
    assert sorted(x.suffix for x in cache.iterdir()) == [".json", ".obj"]  # parts and the record of the runs
    assert second.hausdorff == first.hausdorff and second.tries == first.tries
    assert len(second.parts) == len(first.parts) >= 2
    for a, b in zip(first.parts, second.parts):
        np.testing.assert_allclose(a.vertices, b.vertices, atol=1e-8)
    # a different parameter or a different mesh is a different key
    convex.convex_decomposition(mesh, {"max_convex_hull": 5}, cache)
    assert len(calls) == 2
    assert convex.convex_cache_key(mesh.copy().apply_scale(2.0), first.params) != first.cache_key


def test_hausdorff_of_a_box_against_itself_is_zero():
    box = trimesh.creation.box((0.1, 0.06, 0.04))
    h = convex.convex_hausdorff(box, [box])
    assert h["hausdorff"] < 1e-9


def test_hausdorff_of_a_box_against_a_grown_box_is_the_growth_and_the_corner_diagonal():
    d = 0.002
    box = trimesh.creation.box((0.1, 0.06, 0.04))
    grown = trimesh.creation.box((0.1 + 2 * d, 0.06 + 2 * d, 0.04 + 2 * d))
    h = convex.convex_hausdorff(box, [grown])
    # every point of the box's surface is d from the grown box's surface (measured to its
    # surface although it lies inside it); the grown box's corners are d*sqrt(3) out
    assert h["mesh_to_parts"] == pytest.approx(d, abs=1e-5)
    assert h["parts_to_mesh"] == pytest.approx(d * np.sqrt(3), abs=1e-5)
    assert h["hausdorff"] == max(h["mesh_to_parts"], h["parts_to_mesh"])


def _notched_l(a: float = 0.02, height: float = 0.06) -> tuple[trimesh.Trimesh, list[trimesh.Trimesh]]:
    """An L prism ([0,2a]x[0,a] + [0,a]x[0,2a], extruded) and its two boxes, which overlap."""
    bar = trimesh.creation.box((2 * a, a, height))
    bar.apply_translation([a, a / 2, height / 2])
    post = trimesh.creation.box((a, 2 * a, height))
    post.apply_translation([a / 2, a, height / 2])
    return trimesh.boolean.union([bar, post], engine="manifold"), [bar, post]


def test_hausdorff_of_an_l_against_its_hull_is_the_notch_depth():
    a = 0.02
    l_shape, _ = _notched_l(a)
    h = convex.convex_hausdorff(l_shape, [l_shape.convex_hull])
    # the notch's inner edge is a/sqrt(2) below the hull's face x + y = 3a (inside the
    # hull: measured to its surface); the middle of that face is a/2 from the L
    assert h["mesh_to_parts"] == pytest.approx(a / np.sqrt(2), abs=3e-4)
    assert h["parts_to_mesh"] == pytest.approx(a / 2, abs=3e-4)


def test_hausdorff_counts_only_the_union_surface_of_overlapping_or_touching_parts():
    l_shape, (bar, post) = _notched_l()
    growth = convex.UNION_GROWTH
    assert convex.convex_hausdorff(l_shape, [bar, post])["hausdorff"] < np.sqrt(3) * growth  # overlapping
    # two halves of a box touching along a cut plane: the cut is no surface of the union
    box = trimesh.creation.box((0.1, 0.06, 0.04))
    left = trimesh.creation.box((0.05, 0.06, 0.04))
    left.apply_translation([-0.025, 0, 0])
    right = left.copy().apply_translation([0.05, 0, 0])
    assert convex.convex_hausdorff(box, [left, right])["hausdorff"] < np.sqrt(3) * growth
    # a slit narrower than twice the growth is closed too
    right.apply_translation([growth, 0, 0])
    assert convex.convex_hausdorff(box, [left, right])["hausdorff"] < 2 * growth
    # a 1 mm slit: its walls, 20 mm inside the solid, are out of a finger's reach; the
    # box's surface over it is at most half the slit from a part
    narrow = trimesh.creation.box((0.049, 0.06, 0.04))
    narrow.apply_translation([0.0255, 0, 0])
    h = convex.convex_hausdorff(box, [left, narrow])
    assert h["parts_to_mesh"] < 1e-4 and h["mesh_to_parts"] <= 0.0005 + 1e-6


def test_decomposition_refines_until_within_the_hausdorff_bound(monkeypatch):
    calls = []
    real = convex._run_coacd

    def counting(mesh, params):
        calls.append(params["threshold"])
        return real(mesh, params)

    monkeypatch.setattr(convex, "_run_coacd", counting)
    mesh = _l_shape()
    # one part (the hull) is 15 mm off in the L's notch; two parts fit
    res = convex.convex_decomposition(mesh, {"max_convex_hull": 2, "threshold": 0.9, "max_tries": 4})
    assert res.hausdorff["hausdorff"] * 1000 <= res.params["max_hausdorff_mm"]
    assert len(calls) == len(res.tries) >= 1 and calls == sorted(calls, reverse=True)
    assert res.threshold == calls[-1]
    impossible = convex.convex_decomposition(mesh, {"max_convex_hull": 1, "max_tries": 2, "max_hausdorff_mm": 0.01})
    assert len(impossible.tries) == 2 and impossible.hausdorff["hausdorff"] > 1e-5


def test_simplified_hull_keeps_at_most_the_cap_of_the_parts_vertices_and_stays_inside():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.03)  # 642 vertices
    errors = []
    for cap in (16, 32, 64):
        kept = convex.simplify_hull(sphere.vertices, cap)
        assert len(kept) <= cap
        # a subset of the part's vertices, so its hull lies inside the part
        assert np.all(np.min(np.linalg.norm(kept[:, None] - sphere.vertices[None], axis=2), axis=1) == 0)
        errors.append(convex.convex_hausdorff(sphere, [trimesh.convex.convex_hull(kept)])["hausdorff"])
    assert errors[0] > errors[1] > errors[2] > 0
    assert len(convex.simplify_hull(sphere.vertices[:10], 64)) == 10  # under the cap: unchanged


def test_properties_record_parts_vertices_and_distance_and_warn_above_the_bound(tmp_path, caplog):
    src = _write(_l_shape(), tmp_path / "l.obj")
    props = run_prepare_object(src, tmp_path / "ok", name="ell", variants={"v": {"mass": 0.3}})
    c = props.convex
    assert c["n_parts"] >= 2 and c["n_vertices"] >= 8 * c["n_parts"] - 8
    assert c["max_vertices_per_part"] <= c["params"]["max_part_vertices"]
    assert 0 <= c["hausdorff_mm"] <= 2.0 and c["hausdorff_mm"] == max(c["mesh_to_parts_mm"], c["parts_to_mesh_mm"])
    assert len(c["tries"]) == 1 and c["threshold"] == c["params"]["threshold"]
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    with caplog.at_level(logging.WARNING, logger="graspqm.objects"):
        run_prepare_object(src, tmp_path / "far", name="ell", variants={"v": {"mass": 0.3}},
                           convex={"max_convex_hull": 1, "max_tries": 1})
    assert any("ell" in r.getMessage() and "above the bound of 2.00 mm" in r.getMessage() for r in caplog.records)


def test_unknown_convex_parameter_is_an_input_error():
    with pytest.raises(InputError, match=r"\[convex\.thresh\]"):
        convex.convex_params({"thresh": 0.1})


def test_convex_parts_file_loads_in_pybullet_as_a_compound(tmp_path):
    import pybullet as p

    src = _write(_l_shape(), tmp_path / "l.obj")
    props = run_prepare_object(src, tmp_path / "out", variants={"v": {"mass": 0.3}}, cache_dir=tmp_path / "cache")
    assert props.convex["method"] == "coacd" and props.convex["n_parts"] >= 2
    v = props.variants["v"]
    client = p.connect(p.DIRECT)
    try:
        shape = p.createCollisionShape(
            p.GEOM_MESH, fileName=str(tmp_path / "out" / "convex_parts.obj"), physicsClientId=client
        )
        assert shape >= 0
        body = p.createMultiBody(
            baseMass=v.mass,
            baseCollisionShapeIndex=shape,
            baseInertialFramePosition=props.com.tolist(),
            physicsClientId=client,
        )
        p.changeDynamics(body, -1, mass=v.mass, localInertiaDiagonal=v.principal_inertia.tolist(), physicsClientId=client)
        info = p.getDynamicsInfo(body, -1, physicsClientId=client)
        assert info[0] == pytest.approx(0.3)
        np.testing.assert_allclose(info[2], v.principal_inertia, rtol=1e-6)
        # the reported base position is the centre of mass (docs/simulation.md)
        np.testing.assert_allclose(p.getBasePositionAndOrientation(body, physicsClientId=client)[0], props.com, atol=1e-9)
        lo, hi = (np.array(x) for x in p.getAABB(body, physicsClientId=client))
        # the AABB holds the mesh, give or take pybullet's collision margin
        assert np.all(lo <= props.bounds[0]) and np.all(hi >= props.bounds[1])
        assert np.all(props.bounds[0] - lo < 0.005) and np.all(hi - props.bounds[1] < 0.005)
        # a compound, not one hull: a ray into the L's notch lands on the bar (z = 0.015),
        # where the hull's slope would stop it near z = 0.029
        hit = p.rayTest([-0.03, 0.0, 0.1], [-0.03, 0.0, -0.1], physicsClientId=client)[0]
        assert hit[0] == body and hit[3][2] == pytest.approx(0.015, abs=0.003)
    finally:
        p.disconnect(client)


# ----------------------------------------------------------------------------------
# files


def test_properties_json_round_trip():
    mesh = make_standin("jar_004")
    _, props = prepare_object("jar_004.obj", mesh=_loaded(mesh), variants={"light": {"mass": 0.1}, "heavy": {"density": 1200}})
    text = props.to_json()
    back = ObjectProperties.from_json(text)
    assert back.to_json() == text
    assert isinstance(back.com, np.ndarray) and back.com.shape == (3,)
    assert back.variants["heavy"].inertia.shape == (3, 3)
    assert back.stable_poses[0].transform.shape == (4, 4)
    np.testing.assert_array_equal(back.variants["light"].principal_quat, props.variants["light"].principal_quat)
    assert json.loads(text)["variants"]["heavy"]["density"] == 1200


def _loaded(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    mesh = mesh.copy()
    mesh.metadata["graspqm"] = {"scale": 1.0, "watertight": True, "repaired": False, "mass_from_hull": False}
    return mesh


def test_run_prepare_object_writes_what_load_object_reads(tmp_path):
    src = tmp_path / "toy.stl"
    _write(trimesh.creation.box((60.0, 40.0, 30.0)), src)  # millimetres
    out = tmp_path / "objects" / "toy"
    props = run_prepare_object(src, out, name="toy", scale=0.001, variants={"light": {"mass": 0.2}}, friction=0.7)
    assert sorted(x.name for x in out.iterdir()) == ["convex_parts.obj", "mesh.obj", "properties.json"]
    model = load_object(out)
    assert model.name == "toy"
    assert model.properties.to_json() == props.to_json()
    np.testing.assert_allclose(model.mesh.extents, [0.06, 0.04, 0.03], atol=1e-9)
    assert model.mesh.volume == pytest.approx(props.volume, rel=1e-6)
    assert model.properties.variants["light"].friction == 0.7
    assert len(model.convex_parts) == 1 and model.convex_parts[0].volume == pytest.approx(props.volume, rel=1e-6)


def test_load_object_reads_the_files_it_is_given_and_nothing_beside_them(tmp_path):
    src = tmp_path / "toy.stl"
    _write(trimesh.creation.box((60.0, 40.0, 30.0)), src)
    out = tmp_path / "objects" / "toy"
    run_prepare_object(src, out, name="toy", scale=0.001, variants={"light": {"mass": 0.2}})
    # the three files under other names in three folders: only ObjectFiles can find them
    files = {}
    for kind, name in (("properties", "properties.json"), ("mesh", "mesh.obj"), ("convex", "convex_parts.obj")):
        (tmp_path / kind).mkdir()
        files[kind] = (out / name).rename(tmp_path / kind / f"toy_{kind}{Path(name).suffix}")
    model = load_object(ObjectFiles(**files))
    assert model.name == "toy" and model.convex_path == files["convex"]
    assert len(model.convex_parts) == 1
    assert ObjectFiles.in_folder(out) == ObjectFiles(out / "properties.json", out / "mesh.obj", out / "convex_parts.obj")
    assert ObjectFiles.in_folder(out).folder_name == "toy"
    with pytest.raises(InputError, match="mesh file not found"):
        load_object(ObjectFiles(files["properties"], tmp_path / "nowhere.obj", files["convex"]))


def test_load_object_names_the_missing_file(tmp_path):
    with pytest.raises(InputError, match=r"properties\.json: file not found"):
        load_object(tmp_path)


# ----------------------------------------------------------------------------------
# bounded stable poses


def test_stable_poses_of_a_327680_face_sphere_finish_in_seconds_and_rest_on_the_table():
    import time

    sphere = trimesh.creation.icosphere(subdivisions=7, radius=0.05)
    assert len(sphere.faces) >= 200_000
    t0 = time.process_time()  # CPU time: a loaded machine does not make it fail
    poses, coverage = stable_poses.stable_poses(sphere, np.zeros(3), floor=0.0, max_poses=6)
    seconds = time.process_time() - t0
    assert seconds < 30.0  # trimesh on the full hull: not done after 18 CPU minutes
    assert 1 <= len(poses) <= 6 and 0.0 < coverage <= 1.0 + 1e-9
    for pose in poses:
        rested = trimesh.transform_points(sphere.vertices, pose.transform)
        assert rested[:, 2].min() == pytest.approx(0.0, abs=1e-9)  # the true mesh touches z = 0
        np.testing.assert_allclose(pose.transform[:2, 3], 0.0, atol=1e-9)  # com above the origin


def test_a_small_hull_is_used_as_is_and_a_large_one_is_simplified():
    box = trimesh.creation.box((0.1, 0.06, 0.04))
    assert stable_poses.bounded_hull(box) is None
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.05)  # hull of 20,480 faces
    simple = stable_poses.bounded_hull(sphere)
    assert simple is not None and len(simple.faces) <= stable_poses.POSE_HULL_TARGET_FACES
    assert simple.is_convex
    # inside the true hull, and close to it
    assert np.linalg.norm(simple.vertices, axis=1).max() <= 0.05 + 1e-12
    assert simple.volume > 0.9 * sphere.volume
