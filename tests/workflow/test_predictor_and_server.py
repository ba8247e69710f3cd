"""The predictor ranks new grasps with a model of the tiny study; a real MLflow server serves its runs."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pandas as pd
import pytest
import trimesh

from graspqm.cli import main as cli_main
from graspqm.errors import InputError

from .conftest import REPO

pytestmark = pytest.mark.workflow


def _best_binary_run(workdir: Path, dataset: str) -> pd.Series:
    r = pd.read_parquet(workdir / "results/tables/model_results.parquet")
    r = r[(r["status"] == "ok") & (r["dataset"] == dataset) & (r["label_scheme"] == "binary")]
    return r.sort_values("cv_mean", ascending=False).iloc[0]


def test_predictor_ranks_candidates_on_a_mesh_not_in_the_config(tiny_run, tmp_path, monkeypatch, capsys):
    from graspqm.predict import rank_grasps

    workdir, _ = tiny_run
    run = _best_binary_run(workdir, "barrett")
    mesh = tmp_path / "can_mm.stl"  # a can in millimetres: not one of the study's objects
    trimesh.creation.cylinder(radius=33.0, height=120.0, sections=48).export(mesh)
    uri = f"sqlite:///{workdir / 'results/mlflow.db'}"
    ranked = rank_grasps(REPO / "config/hands/barrett/hand.yaml", mesh, run["model_uri"],
                         workdir / "results/barrett/thresholds.parquet", scale=0.001, n_candidates=6, seed=1,
                         tracking_uri=uri)
    assert len(ranked) == 6
    assert ranked["p_success"].between(0, 1).all()
    assert ranked["p_success"].is_monotonic_decreasing and list(ranked["rank"]) == list(range(1, 7))
    assert {"px", "qw", "q_final", "Q_A1_norm"} <= set(ranked.columns)

    # the command line does the same and writes the file
    out = tmp_path / "ranked.csv"
    code = cli_main(["rank", "--hand", str(REPO / "config/hands/barrett/hand.yaml"), "--mesh", str(mesh),
                     "--scale", "0.001", "--model", run["model_uri"], "--tracking-uri", uri,
                     "--thresholds", str(workdir / "results/barrett/thresholds.parquet"), "--n", "4",
                     "--out", str(out)])
    assert code == 0 and len(pd.read_csv(out)) == 4

    # from the study's folder without --tracking-uri, --out and --mass: each default is announced, the
    # study's store is used, and the ranked table is the only file written
    before = set(workdir.rglob("*"))
    monkeypatch.chdir(workdir)
    capsys.readouterr()
    code = cli_main(["rank", "--hand", str(REPO / "config/hands/barrett/hand.yaml"), "--mesh", str(mesh),
                     "--scale", "0.001", "--model", run["model_uri"], "--thresholds",
                     "results/barrett/thresholds.parquet", "--n", "2"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert f"using sqlite:///{workdir / 'results/mlflow.db'}" in err
    assert "--out not given" in err and "--mass not given: the object weighs 200 g" in err
    assert set(workdir.rglob("*")) - before == {workdir / "ranked_grasps.csv"}
    (workdir / "ranked_grasps.csv").unlink()


def test_predictor_refuses_a_hand_the_model_was_not_trained_for(tiny_run, tmp_path):
    from graspqm.predict import rank_grasps

    workdir, _ = tiny_run
    run = _best_binary_run(workdir, "barrett")
    with pytest.raises(InputError, match="trained for hand"):
        rank_grasps(REPO / "config/hands/sdh/hand.yaml", REPO / "resources/objects/jar_004.obj",
                    run["model_uri"], workdir / "results/barrett/thresholds.parquet",
                    tracking_uri=f"sqlite:///{workdir / 'results/mlflow.db'}")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_mlflow_server_serves_the_runs_and_a_model(tiny_run):
    import mlflow

    workdir, _ = tiny_run
    port = _free_port()
    mlflow_bin = str(Path(sys.executable).with_name("mlflow"))
    server = subprocess.Popen(
        [mlflow_bin, "server", "--backend-store-uri", f"sqlite:///{workdir / 'results/mlflow.db'}",
         "--host", "127.0.0.1", "--port", str(port), "--workers", "1"],
        cwd=workdir, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    try:
        for _ in range(120):  # bounded wait for start-up
            try:
                urllib.request.urlopen(f"{base}/health", timeout=1)
                break
            except OSError:
                time.sleep(0.5)
        else:
            pytest.fail("mlflow server did not start")
        req = urllib.request.Request(f"{base}/api/2.0/mlflow/experiments/get-by-name?experiment_name=tiny_study")
        exp = json.load(urllib.request.urlopen(req, timeout=10))["experiment"]
        body = json.dumps({"experiment_ids": [exp["experiment_id"]], "max_results": 1000}).encode()
        req = urllib.request.Request(f"{base}/api/2.0/mlflow/runs/search", data=body,
                                     headers={"Content-Type": "application/json"})
        runs = json.load(urllib.request.urlopen(req, timeout=10))["runs"]
        parents = [r for r in runs if not any(t["key"] == "mlflow.parentRunId" for t in r["data"].get("tags", []))]
        assert len(parents) >= 1
        best = _best_binary_run(workdir, "barrett")
        run_id = best["run_id"]
        assert run_id in {r["info"]["run_id"] for r in runs}
        # the model, through the server (the same source the MLflow UI shows)
        mlflow.set_tracking_uri(base)
        model = mlflow.sklearn.load_model(best["model_uri"])
        assert hasattr(model, "predict_proba")
    finally:
        mlflow.set_tracking_uri(None)
        server.terminate()
        server.wait(timeout=30)
