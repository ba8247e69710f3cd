"""Stand-in objects: committed meshes match the generator; shapes fit the hands."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from graspqm import standins

RESOURCES = Path(__file__).resolve().parents[2] / "resources" / "objects"


@pytest.fixture(scope="module")
def built() -> dict[str, trimesh.Trimesh]:
    return {name: standins.make_standin(name) for name in standins.NAMES}


def test_the_default_study_uses_exactly_the_generated_standins():
    # the paper's nine objects: the default config's objects are the stand-ins, each read from
    # the committed mesh of its own name (checked against the generator below)
    config = yaml.safe_load((RESOURCES.parents[1] / "config" / "config.yaml").read_text())
    assert sorted(config["objects"]) == sorted(standins.NAMES)
    assert len(standins.NAMES) == 9
    for name, entry in config["objects"].items():
        assert entry["mesh"] == f"resources/objects/{name}.obj"


@pytest.mark.parametrize("name", standins.NAMES)
def test_committed_mesh_equals_what_the_generator_makes(built, name):
    path = RESOURCES / f"{name}.obj"
    assert path.is_file(), f"{path} missing: run python -m graspqm.standins resources/objects"
    committed = trimesh.load_mesh(path, process=False)
    mesh = built[name]
    assert committed.vertices.shape == mesh.vertices.shape, "regenerate resources/objects"
    np.testing.assert_allclose(committed.vertices, mesh.vertices, atol=1e-7)
    np.testing.assert_array_equal(committed.faces, mesh.faces)


def test_generator_is_deterministic(built):
    again = standins.make_standin("toaster_001")  # the one with the most booleans
    np.testing.assert_array_equal(again.vertices, built["toaster_001"].vertices)
    np.testing.assert_array_equal(again.faces, built["toaster_001"].faces)


@pytest.mark.parametrize("name", standins.NAMES)
def test_standin_is_a_modest_watertight_solid_standing_on_its_base(built, name):
    mesh = built[name]
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    assert len(mesh.faces) <= 3000
    lo, hi = mesh.bounds
    assert lo[2] == pytest.approx(0.0, abs=1e-12)  # base on z = 0
    np.testing.assert_allclose((lo[:2] + hi[:2]) / 2, 0.0, atol=1e-12)  # base centred
    # sized for the Barrett hand and the SDH: graspable across 50-130 mm, nothing huge
    assert 0.045 <= mesh.extents.min() <= 0.130
    assert mesh.extents.max() <= 0.200


def test_several_standins_fit_an_80_mm_parallel_jaw(built):
    narrow = [n for n, m in built.items() if m.extents[:2].min() < 0.080]
    assert len(narrow) >= 5, narrow


@pytest.mark.parametrize("name, wall", [("bowl_022", 0.005), ("bowl_025", 0.0045)])
def test_bowl_is_open_with_a_wall_at_least_4_mm(built, name, wall):
    bowl = built[name]
    assert bowl.volume < 0.35 * bowl.convex_hull.volume  # open: mostly cavity
    # points pushed half the wall inwards from the surface stay that far from it:
    # the wall is at least `wall` thick everywhere (away from the rim's corners)
    points, faces = trimesh.sample.sample_surface_even(bowl, 300, seed=1)
    keep = points[:, 2] < bowl.bounds[1, 2] - wall
    inner = points[keep] - 0.5 * 0.004 * bowl.face_normals[faces[keep]]
    depth = trimesh.proximity.signed_distance(bowl, inner)
    assert np.all(depth >= 0.002 - 1e-4)
    # straight down the axis: the bottom is a solid plate of the wall's thickness
    hits, _, _ = bowl.ray.intersects_location([[0, 0, 1.0]], [[0, 0, -1.0]])
    np.testing.assert_allclose(np.sort(hits[:, 2]), [0.0, wall], atol=1e-9)


def test_write_standins_and_the_command_line_write_obj_files(tmp_path, capsys):
    paths = standins.write_standins(tmp_path / "a", names=("lemon_003",))
    assert [p.name for p in paths] == ["lemon_003.obj"]
    standins.main([str(tmp_path / "b")])
    written = sorted(p.name for p in (tmp_path / "b").iterdir())
    assert written == sorted(f"{n}.obj" for n in standins.NAMES)
    assert (tmp_path / "b" / "lemon_003.obj").read_text() == paths[0].read_text()
    assert "lemon_003.obj" in capsys.readouterr().out


def test_unknown_standin_name_lists_the_known_ones():
    with pytest.raises(KeyError, match="bottle_050"):
        standins.make_standin("teapot")
