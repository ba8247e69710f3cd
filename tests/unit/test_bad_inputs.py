"""A catalogue of bad and odd inputs, as a new user gives them, and what each must give.

Every case builds its input in a temporary folder and names its expected outcome: an
``InputError`` naming the file (and the key, where there is one) and the problem, with
no output left behind; or acceptance with a named WARNING in the log. Each runs in
seconds.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import trimesh
import yaml

from graspqm.configcheck import check_config, config_path, validate_config
from graspqm.errors import InputError
from graspqm.hands import load_hand
from graspqm.io import read_parquet, write_parquet
from graspqm.objects import load_object, prepare_object
from graspqm.stages.hands import run_check_hand
from graspqm.stages.objects import run_prepare_object

from .test_hands import write_user_hand

REPO = Path(__file__).resolve().parents[2]
SCHEMA = REPO / "workflow/schemas/config.schema.yaml"


@dataclass
class Case:
    """``action()`` runs the input through the code; ``names``: what the error must contain (the file
    first); ``warning``: the text a WARNING record must contain when the input is accepted;
    ``outputs``: files that must not exist after an error."""

    action: Callable[[], object]
    names: list[str] = field(default_factory=list)
    warning: str | None = None
    outputs: list[Path] = field(default_factory=list)
    max_lines: int = 8


CASES: dict[str, Callable[[Path], Case]] = {}


def case(fn):
    CASES[fn.__name__] = fn
    return fn


# ------------------------------------------------------------------------------ meshes


def _prepare(mesh_path: Path, tmp: Path, **kw) -> Case:
    out = tmp / "out"
    return Case(lambda: run_prepare_object(mesh_path, out, name="obj", cache_dir=tmp / "cache", **kw),
                outputs=[out / "mesh.obj", out / "convex_parts.obj", out / "properties.json"])


def _measure(mesh_path: Path, **kw) -> Case:
    """An input expected to be accepted: loaded and measured (no convex decomposition, which costs seconds)."""
    return Case(lambda: prepare_object(mesh_path, name="obj", **kw))


def _box(tmp: Path, extents, name="box.obj") -> Path:
    path = tmp / name
    trimesh.creation.box(extents).export(path)
    return path


@case
def box_in_millimetres_without_scale(tmp):
    c = _prepare(_box(tmp, (60.0, 40.0, 30.0)), tmp)
    c.names = ["box.obj", "[scale]", "largest extent is 60 m", "millimetres", "`scale: 0.001`", "allow_any_size"]
    return c


@case
def box_in_millimetres_with_allow_any_size(tmp):
    c = _measure(_box(tmp, (60.0, 40.0, 30.0)), allow_any_size=True)
    c.warning = "largest extent is 60 m after scale 1, outside the plausible 5 mm - 1 m"
    return c


@case
def box_two_metres_long(tmp):
    c = _measure(_box(tmp, (2.0, 0.5, 0.5)))
    c.warning = "if the file is in centimetres, set `scale: 0.01`"
    return c


@case
def box_of_three_millimetres(tmp):
    c = _measure(_box(tmp, (0.003, 0.002, 0.002)))
    c.warning = "largest extent is 0.003 m"
    return c


@case
def box_of_half_a_millimetre(tmp):
    c = _prepare(_box(tmp, (0.0005, 0.0004, 0.0004)), tmp)
    c.names = ["box.obj", "[scale]", "largest extent is 0.0005 m", "allow_any_size"]
    return c


@case
def two_disjoint_parts(tmp):
    a = trimesh.creation.box((0.04, 0.04, 0.04))
    b = trimesh.creation.box((0.04, 0.04, 0.04))
    b.apply_translation([0.1, 0, 0])
    path = tmp / "pair.obj"
    trimesh.util.concatenate([a, b]).export(path)
    c = _measure(path)
    c.warning = "mesh has 2 disjoint parts"
    return c


@case
def inside_out_box(tmp):
    box = trimesh.creation.box((0.06, 0.04, 0.03))
    path = tmp / "inverted.obj"
    trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False).export(path)
    c = _measure(path)
    c.warning = "mesh was inside out"
    return c


@case
def box_with_a_missing_face(tmp):
    box = trimesh.creation.box((0.06, 0.04, 0.03))
    path = tmp / "open.obj"
    trimesh.Trimesh(box.vertices, box.faces[1:], process=False).export(path)
    c = _measure(path)
    c.warning = "faces added to fill its holes"
    return c


@case
def open_bowl_that_cannot_be_closed(tmp):
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    keep = sphere.triangles_center[:, 2] < 0.01  # the top cut off: a large hole
    path = tmp / "bowl.obj"
    trimesh.Trimesh(sphere.vertices, sphere.faces[keep]).export(path)
    c = _measure(path)
    c.warning = "use its convex hull"
    return c


@case
def empty_mesh_file(tmp):
    path = tmp / "empty.obj"
    path.write_text("")
    c = _prepare(path, tmp)
    c.names = ["empty.obj", "mesh file is empty"]
    return c


@case
def text_that_is_not_a_mesh(tmp):
    path = tmp / "notes.obj"
    path.write_text("these are my notes about the mug\n")
    c = _prepare(path, tmp)
    c.names = ["notes.obj", "no faces"]
    return c


@case
def mesh_with_a_nan_vertex(tmp):
    path = tmp / "nan.obj"
    path.write_text("v 0 0 0\nv 0.05 0 0\nv 0 nan 0\nv 0 0 0.05\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n")
    c = _prepare(path, tmp)
    c.names = ["nan.obj", "1 vertices with NaN"]
    return c


@case
def flat_square(tmp):
    path = tmp / "flat.obj"
    path.write_text("v 0 0 0\nv 0.05 0 0\nv 0.05 0.05 0\nv 0 0.05 0\nf 1 2 3\nf 1 3 4\n")
    c = _prepare(path, tmp)
    c.names = ["flat.obj", "mesh is flat"]
    return c


@case
def negative_scale(tmp):
    c = _prepare(_box(tmp, (0.06, 0.04, 0.03)), tmp, scale=-0.001)
    c.names = ["box.obj", "[scale]", "positive number"]
    return c


# ------------------------------------------------------------------------------ configs


def _config(tmp: Path, edit=None) -> tuple[dict, Path]:
    cfg = yaml.safe_load((REPO / "config/tiny.yaml").read_text())
    if edit:
        edit(cfg)
    path = tmp / "study.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return cfg, path


def _check(cfg, path) -> Callable[[], None]:
    def run():
        validate_config(cfg, SCHEMA, path)
        check_config(cfg, path, resolve=lambda p: config_path(p, REPO))
    return run


@case
def config_top_level_typo(tmp):
    cfg, path = _config(tmp, lambda c: c.update(sed=c.pop("seed")))
    return Case(_check(cfg, path), ["study.yaml", "[sed]", "unknown key", "did you mean 'seed'"], max_lines=3)


@case
def config_value_of_the_wrong_type(tmp):
    cfg, path = _config(tmp, lambda c: c["candidates"].update(n_accepted="many"))
    return Case(_check(cfg, path), ["study.yaml", "[candidates.n_accepted]", "'many' is not of type 'integer'"],
                max_lines=3)


@case
def config_protocol_key_typo(tmp):
    cfg, path = _config(tmp, lambda c: c["simulation"]["protocol"].update(hold_second=2.0))
    return Case(_check(cfg, path), ["study.yaml", "[protocol.hold_second]", "unknown key", "did you mean 'hold_seconds'"],
                max_lines=1)


@case
def config_perturbations_draws_below_samples(tmp):
    cfg, path = _config(tmp, lambda c: c["simulation"]["perturbations"].update(max_draws=2))
    return Case(_check(cfg, path), ["study.yaml", "[perturbations.max_draws]", "below pose_noise.samples 3"],
                max_lines=1)


@case
def config_variant_with_mass_and_density(tmp):
    cfg, path = _config(tmp, lambda c: c["objects"]["lemon_003"]["variants"]["standard"].update(density=900))
    return Case(_check(cfg, path), ["study.yaml", "[objects.lemon_003.variants.standard]", "exactly one of mass or density"],
                max_lines=3)


@case
def config_object_under_a_hand_not_defined(tmp):
    cfg, path = _config(tmp, lambda c: c["hands"]["barrett"]["objects"].update(mug_001=["light"]))
    return Case(_check(cfg, path), ["study.yaml", "[hands.barrett.objects.mug_001]", "not defined under `objects`"],
                max_lines=1)


@case
def config_undefined_weight_variant(tmp):
    cfg, path = _config(tmp, lambda c: c["hands"]["barrett"]["objects"].update(bottle_047=["light", "medium"]))
    return Case(_check(cfg, path), ["study.yaml", "[hands.barrett.objects.bottle_047]", "weight variant 'medium'",
                                    "defined: heavy, light"], max_lines=1)


@case
def config_mesh_file_missing(tmp):
    cfg, path = _config(tmp, lambda c: c["objects"]["lemon_003"].update(mesh="resources/objects/lemon_3.obj"))
    return Case(_check(cfg, path), ["study.yaml", "[objects.lemon_003.mesh]", "lemon_3.obj not found"], max_lines=1)


@case
def config_sidecar_file_missing(tmp):
    cfg, path = _config(tmp, lambda c: c["hands"]["barrett"].update(sidecar="config/hands/baret/hand.yaml"))
    return Case(_check(cfg, path), ["study.yaml", "[hands.barrett.sidecar]", "baret/hand.yaml not found"],
                max_lines=1)


@case
def config_dataset_of_an_unknown_hand(tmp):
    cfg, path = _config(tmp, lambda c: c.update(datasets={"both": ["barrett", "sdh"]}))
    return Case(_check(cfg, path), ["study.yaml", "[datasets.both]", "hand 'sdh' is not defined"], max_lines=1)


@case
def config_hand_whose_sidecar_is_not_yaml(tmp):
    shutil.copytree(REPO / "config/hands/barrett", tmp / "barrett")
    (tmp / "barrett/hand.yaml").write_text("urdf: hand.urdf\npalm_link: [unclosed\n")
    cfg, path = _config(tmp, lambda c: c["hands"]["barrett"].update(sidecar=str(tmp / "barrett/hand.yaml")))
    return Case(_check(cfg, path), ["study.yaml", "[hands.barrett.sidecar]", "barrett/hand.yaml", "not valid YAML"])


@case
def config_hand_whose_urdf_is_broken(tmp):
    shutil.copytree(REPO / "config/hands/barrett", tmp / "barrett")
    (tmp / "barrett/hand.urdf").write_text("<robot name='b'><link name='palm'></robot>")
    cfg, path = _config(tmp, lambda c: c["hands"]["barrett"].update(sidecar=str(tmp / "barrett/hand.yaml")))
    return Case(_check(cfg, path), ["study.yaml", "[hands.barrett.sidecar]", "hand.urdf", "not valid XML"], max_lines=2)


# ------------------------------------------------------------------------------ hands


@case
def sidecar_names_a_link_the_urdf_lacks(tmp):
    shutil.copytree(REPO / "config/hands/barrett", tmp / "barrett")
    side = tmp / "barrett/hand.yaml"
    raw = yaml.safe_load(side.read_text())
    raw["contact_links"] = [*raw["contact_links"], "bh_f4_dist"]
    side.write_text(yaml.safe_dump(raw))
    return Case(lambda: load_hand(side), ["hand.yaml", "contact_links[", "'bh_f4_dist' is not in hand.urdf"])


@case
def palm_a_fixed_child_of_the_urdf_root(tmp):
    side = write_user_hand(tmp / "myhand", mounted=True)
    out = tmp / "hand.json"
    return Case(lambda: run_check_hand(side, out), ["hand.yaml", "[palm_link]", "must be the root link",
                                                    "its root is 'base'"], outputs=[out])


@case
def urdf_finger_inertia_of_one_kg_m2(tmp):
    shutil.copytree(REPO / "config/hands/barrett", tmp / "barrett")
    urdf = tmp / "barrett/hand.urdf"
    text = urdf.read_text()
    start = text.index('<link name="bh_f1_prox"')
    i = text.index("<inertia ", start)
    j = text.index("/>", i)
    urdf.write_text(text[:i] + '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"' + text[j:])
    out = tmp / "hand.json"
    return Case(lambda: run_check_hand(tmp / "barrett/hand.yaml", out, logging.getLogger("graspqm.test")),
                warning="link bh_f1_prox: largest principal inertia 1 kg m^2")


# ------------------------------------------------------------------------------ intermediates


@case
def truncated_candidates_parquet(tmp):
    path = tmp / "results/barrett/bottle/candidates.parquet"
    write_parquet(pd.DataFrame({"grasp_id": [f"g{i}" for i in range(500)], "x": np.arange(500.0)}), path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return Case(lambda: read_parquet(path), [str(path), "truncated or corrupt", "delete it and rerun snakemake"])


@case
def truncated_metrics_input_of_a_job(tmp):
    from graspqm.stages.metrics import run_normalise

    metrics = tmp / "metrics.parquet"
    write_parquet(pd.DataFrame({"grasp_id": ["a", "b"], "Q_A1": [0.1, 0.2]}), metrics)
    metrics.write_bytes(metrics.read_bytes()[:40])
    out = tmp / "metrics_norm.parquet"
    return Case(lambda: run_normalise(metrics, tmp / "thresholds.parquet", out),
                [str(metrics), "unreadable Parquet file", "delete it"], outputs=[out])


@case
def properties_json_cut_short(tmp):
    out = tmp / "obj"
    run_prepare_object(_box(tmp, (0.06, 0.04, 0.03)), out, name="box", cache_dir=tmp / "cache")
    props = out / "properties.json"
    props.write_text(props.read_text()[:200])
    return Case(lambda: load_object(out), ["properties.json", "not valid JSON", "delete it and rerun"])


@case
def mesh_obj_cut_short(tmp):
    out = tmp / "obj"
    run_prepare_object(_box(tmp, (0.06, 0.04, 0.03)), out, name="box", cache_dir=tmp / "cache")
    mesh = out / "mesh.obj"
    lines = mesh.read_text().splitlines()
    mesh.write_text("\n".join(lines[: len(lines) - 4]) + "\n")
    return Case(lambda: load_object(out), ["mesh.obj", "faces, properties.json says", "delete it"])


# ------------------------------------------------------------------------------ predictor


@case
def rank_without_a_tracking_store(tmp, monkeypatch=None):
    from graspqm.predict import resolve_tracking_uri

    store = tmp / "results/mlflow.db"
    return Case(lambda: resolve_tracking_uri("runs:/0123/model", None, store=store),
                ["runs:/0123/model", "[tracking_uri]", "mlflow.db does not exist", "--tracking-uri"],
                outputs=[store, tmp / "mlflow.db"])


# ------------------------------------------------------------------------------ the test


def test_the_catalogue_has_at_least_twenty_cases():
    assert len(CASES) >= 20


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_or_odd_input_gives_its_expected_outcome(name, tmp_path, caplog, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    c = CASES[name](tmp_path)
    caplog.set_level(logging.INFO)
    if c.names:
        with pytest.raises(InputError) as info:
            c.action()
        message = str(info.value)
        for text in c.names:
            assert text in message, (text, message)
        assert message.startswith(str(info.value.path)) and info.value.path  # the file comes first
        assert len(message.splitlines()) <= c.max_lines, message
        for out in c.outputs:
            assert not out.exists(), out  # no partial output
        assert not list(tmp_path.rglob(".*.tmp"))  # no temporary file left behind
    else:
        c.action()
        warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
        assert any(c.warning in w for w in warnings), warnings
