"""The tiny config runs end to end; the default config plans without error; reruns touch only what changed."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pandas as pd
import pytest
import yaml

from .conftest import REPO, snakemake

pytestmark = pytest.mark.workflow


def job_counts(text: str) -> dict[str, int]:
    """Parse the 'Job stats' table of a dry run into {rule: count}."""
    return {m[1]: int(m[2]) for m in re.finditer(r"^([a-z_]+)\s+(\d+)$", text, re.M)}


def test_default_config_dry_run_lists_jobs(tmp_path):
    proc = snakemake(tmp_path, "-n", configfile=None)
    counts = job_counts(proc.stdout + proc.stderr)
    # the paper's nine objects; Barrett on 2 of them, the SDH on all 9
    assert counts["prepare_object"] == 9
    assert counts["check_hand"] == 2
    assert counts["sample_candidates"] == 11
    # shards of about 4,000 planned executions: a Barrett pair plans 400 x 4 poses x 2 variants x 4 draws
    # (min_votes 8 over 2 variants) = 12,800 (4 shards), an SDH pair 300 x 4 x 1 x 8 = 9,600 (3 shards)
    assert counts["simulate_shard"] == 2 * 4 + 9 * 3
    assert counts["build_dataset"] == 3  # barrett, sdh, combined
    assert counts["init_mlflow"] == 1


def test_cluster_profile_sizes_every_heavy_job_and_groups_the_small_ones(tmp_path):
    proc = snakemake(tmp_path, "-n", "--workflow-profile", str(REPO / "profiles/slurm"), "--executor", "dryrun",
                     env={"SBATCH_ACCOUNT": "acct_42", "SBATCH_PARTITION": "short"})
    text = proc.stdout + proc.stderr
    assert "slurm_account=acct_42" in text and "slurm_partition=short" in text  # from the environment
    heavy = {"prepare_object", "sample_candidates", "compute_metrics", "simulate_shard", "select_models",
             "render_grasps"}
    sizes = {}
    for m in re.finditer(r"^\s*rule (\w+):\n(.*?)^\s*resources: ([^\n]*)$", text, re.M | re.S):
        sizes.setdefault(m[1], set()).add(m[3])
    assert heavy <= set(sizes), set(sizes)
    for rule in heavy:  # each its own mem_mb and runtime, not the profile's fallback (mem_mb=1000, runtime=30)
        for res in sizes[rule]:
            assert "mem_mb=1000," not in res and not res.endswith("runtime=30"), (rule, res)
    # candidates and metrics of the two pairs share one cluster job
    assert len(re.findall(r"Group job pair", text)) == 1


def test_tiny_run_builds_objects_and_hands(tiny_run):
    workdir, _ = tiny_run
    for obj in ("lemon_003", "bottle_047"):
        props = json.loads((workdir / f"results/objects/{obj}/properties.json").read_text())
        assert props["rho"] > 0.01
        assert (workdir / f"results/objects/{obj}/convex_parts.obj").stat().st_size > 0
    for hand in ("barrett", "parallel_jaw"):
        summary = json.loads((workdir / f"results/hands/{hand}/hand.json").read_text())
        assert summary["joints"]
    assert (workdir / "logs/prepare_object/lemon_003.log").exists()


def test_metrics_are_reproducible_from_the_stored_contacts(tiny_run):
    from graspqm.hands import load_hand
    from graspqm.metrics import SEVEN, candidate_metrics
    from graspqm.objects import load_object

    workdir, _ = tiny_run
    for hand, obj in (("barrett", "bottle_047"), ("parallel_jaw", "lemon_003")):
        cands = pd.read_parquet(workdir / f"results/{hand}/{obj}/candidates.parquet")
        stored = pd.read_parquet(workdir / f"results/{hand}/{obj}/metrics.parquet")
        props = load_object(workdir / f"results/objects/{obj}").properties
        again = candidate_metrics(cands, props, load_hand(REPO / f"config/hands/{hand}/hand.yaml"))
        assert len(stored) == len(cands) > 0
        np.testing.assert_allclose(again[list(SEVEN)].to_numpy(), stored[list(SEVEN)].to_numpy(), rtol=1e-9, atol=1e-12)


def test_dataset_has_one_row_per_non_excluded_execution(tiny_run):
    workdir, _ = tiny_run
    ex = pd.concat([pd.read_parquet(workdir / f"results/{h}/{o}/executions.parquet")
                    for h, o in (("barrett", "bottle_047"), ("parallel_jaw", "lemon_003"))])
    combined = pd.read_parquet(workdir / "results/datasets/combined.parquet")
    min_votes = yaml.safe_load((REPO / "config/tiny.yaml").read_text())["simulation"]["perturbations"]["min_votes"]
    voting = ex[ex["outcome"] != "excluded"]
    votes = voting.groupby("grasp_id").size()
    enough = votes[votes >= min_votes].index
    assert len(combined) == int(voting["grasp_id"].isin(enough).sum())  # the paper policy, the headline
    assert (combined["votes"] >= min_votes).all()
    labels = pd.read_parquet(workdir / "results/datasets/combined_labels.parquet")
    short = labels[labels["object"] == "TOTAL"]["short_clusters"].sum()
    assert short == int(((votes > 0) & (votes < min_votes)).sum())
    log = (workdir / "logs/build_dataset/combined.log").read_text()
    assert "left out with fewer than min_votes" in log
    assert set(combined["category"]) <= {"robust", "fragile", "futile"}
    # a cluster's category agrees with its outcomes, and its success rate with its votes
    for gid, g in combined.groupby("grasp_id"):
        outs = voting.loc[voting["grasp_id"] == gid, "outcome"]
        want = "robust" if set(outs) == {"stable"} else "futile" if set(outs) == {"unstable"} else "fragile"
        assert set(g["category"]) == {want}
        assert g["success_rate"].iloc[0] == pytest.approx((outs == "stable").mean())
        assert g["ci_low"].iloc[0] <= g["success_rate"].iloc[0] <= g["ci_high"].iloc[0]


def test_executions_record_draws_tilts_and_the_run_on_outcome(tiny_run):
    workdir, _ = tiny_run
    ex = pd.read_parquet(workdir / "results/barrett/bottle_047/executions.parquet")
    assert {"noise_draw", "gravity_tilt_deg", "final_outcome", "final_failure_mode"} <= set(ex.columns)
    ran = ex[ex["failure_mode"] != "infeasible_pose"]
    assert set(ran["gravity_tilt_deg"]) <= {0.0, 45.0, 90.0}
    assert (ran.loc[ran["noise_draw"] == 0, "gravity_tilt_deg"] == 0).all()
    # common random numbers: both weight variants of a draw got the same noise
    noise = ran.pivot_table(index=["grasp_id", "stable_pose", "noise_draw"], columns="weight_variant",
                            values="noise_dx")
    np.testing.assert_array_equal(noise["light"].to_numpy(), noise["heavy"].to_numpy())
    sens = pd.read_csv(workdir / "results/tables/label_sensitivity.csv")
    assert set(sens["policy"]) == {"paper", "outcome"} and "changed_vs_headline" in sens.columns


def test_tables_carry_the_papers_columns_and_numbers(tiny_run):
    workdir, _ = tiny_run
    t2 = pd.read_csv(workdir / "results/tables/table2.csv")
    assert {"paper_train_mean", "paper_train_std", "paper_test", "cv_mean", "test_accuracy",
            "baseline_accuracy"} <= set(t2.columns)
    knn_binary = t2[(t2["classifier"] == "knn") & (t2["label_scheme"] == "binary")]
    assert knn_binary["paper_test"].iloc[0] == pytest.approx(0.71)
    assert "Paper" in (workdir / "results/tables/table2.md").read_text()
    assert "\\begin{tabular}" in (workdir / "results/tables/table1.tex").read_text()


def test_mlflow_runs_have_params_metrics_artifacts_and_a_loadable_model(tiny_run):
    import mlflow
    from mlflow.tracking import MlflowClient

    workdir, _ = tiny_run
    uri = f"sqlite:///{workdir / 'results/mlflow.db'}"
    mlflow.set_tracking_uri(uri)
    every = mlflow.search_runs(experiment_names=["tiny_study"], max_results=50_000)
    mlflow.set_tracking_uri(None)
    parent = every.get("tags.mlflow.parentRunId")
    runs = every[parent.isna()] if parent is not None else every
    results = pd.read_parquet(workdir / "results/tables/model_results.parquet")
    assert len(runs) == int((results["status"] == "ok").sum()) > 0
    assert runs["tags.mlflow.runName"].is_unique and (runs["tags.graspqm.superseded"] == "false").all()
    assert runs["tags.graspqm.key"].is_unique
    for p in ("classifier", "grid", "best_params", "dataset", "hands", "objects", "label_scheme", "features",
              "seed", "config_digest", "code_version"):
        assert runs[f"params.{p}"].notna().all(), p
    for m in ("cv_mean", "cv_std", "test_accuracy", "balanced_accuracy", "macro_f1", "baseline_accuracy"):
        assert runs[f"metrics.{m}"].notna().all(), m
    client = MlflowClient(tracking_uri=uri)
    run = runs.iloc[0]
    names = {a.path for a in client.list_artifacts(run["run_id"])}
    assert any("confusion" in n for n in names) and any("cv_results" in n for n in names)
    children = every[parent == run["run_id"]]
    assert len(children) >= 1  # grid points as child runs
    from graspqm.tracking import load_model

    model = load_model(run["tags.graspqm.model_uri"], tracking_uri=uri)
    ds = pd.read_parquet(workdir / f"results/datasets/{run['params.dataset']}.parquet")
    X = ds[json.loads(run["params.features"])].astype(float).head(5)
    assert len(model.predict(X)) == 5


def test_report_builds_with_every_figure(tiny_run):
    from PIL import Image

    workdir, _ = tiny_run
    snakemake(workdir, "--report", "results/report.html")
    html = (workdir / "results/report.html").read_text(errors="ignore")
    assert len(html) > 50_000 and "metric_distributions" in html
    for table in ("run_summary", "table1", "table2", "summary", "label_sensitivity"):  # shown in the page
        assert f"results/tables/{table}.html" in html, table
        page = (workdir / f"results/tables/{table}.html").read_text()
        csv = workdir / f"results/tables/{table}.csv"
        if table in ("run_summary", "table2") or len(pd.read_csv(csv)) > 0:
            assert "<table" in page and "</table>" in page, table
        else:  # a tiny study may have too little data for an experiment: the page says so
            assert "(none)" in page and "<table" not in page, table
    for png in (workdir / "results/figures").glob("*.png"):
        a = np.asarray(Image.open(png).convert("L"), dtype=float)
        assert a.std() > 5, png  # not blank


def test_changing_one_grid_reruns_only_its_model_jobs(tiny_run, tmp_path):
    workdir, _ = tiny_run
    cfg = yaml.safe_load((REPO / "config/tiny.yaml").read_text())
    cfg["models"]["grids"] = {"tree": {"max_depth": [2, 4]}}
    path = workdir / "tiny_edited.yaml"
    path.write_text(yaml.safe_dump(cfg))
    proc = snakemake(workdir, "-n", configfile=str(path))
    counts = job_counts(proc.stdout + proc.stderr)
    upstream = {"prepare_object", "check_hand", "sample_candidates", "compute_metrics", "simulate_shard",
                "gather_executions", "fit_thresholds", "normalise_metrics", "build_dataset", "init_mlflow"}
    assert not upstream & set(counts), counts
    n_tree_jobs = sum(1 for f in (workdir / "results/models").rglob("results.parquet")
                      if "tree" in set(pd.read_parquet(f)["classifier"]))
    assert counts["select_models"] == n_tree_jobs > 0
    assert counts["make_tables"] == 1


def test_rerun_after_completion_has_nothing_to_do(tiny_run):
    workdir, _ = tiny_run
    proc = snakemake(workdir, "-n")
    assert "Nothing to be done" in proc.stdout + proc.stderr


@pytest.mark.parametrize("edit, key, problem", [
    (lambda c: c["hands"]["barrett"]["objects"].update(bottle_047=["light", "medium"]),
     "hands.barrett.objects.bottle_047", "weight variant 'medium' is not defined"),
    (lambda c: c.update(sed=c.pop("seed")), "sed", "did you mean 'seed'"),
    (lambda c: c["simulation"]["perturbations"].update(min_votes=0), "simulation.perturbations.min_votes",
     "less than the minimum of 1"),
    (lambda c: c["simulation"]["perturbations"].update(gravity_tilts_deg=[0, 200]),
     "simulation.perturbations.gravity_tilts_deg.1", "greater than the maximum of 180"),
    (lambda c: c["simulation"].update(exclusion_policy="lenient"), "simulation.exclusion_policy",
     "is not one of ['paper', 'outcome']"),
    (lambda c: c["simulation"]["protocol"].update(hold_second=2.0), "protocol.hold_second",
     "did you mean 'hold_seconds'"),  # the schema leaves protocol open: graspqm.config's parse, before any job
])
def test_a_bad_config_stops_the_dry_run_with_one_short_message(tmp_path, edit, key, problem):
    cfg = yaml.safe_load((REPO / "config/tiny.yaml").read_text())
    edit(cfg)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(cfg))
    proc = snakemake(tmp_path, "-n", configfile=str(path), check=False)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert f"{path} [{key}]:" in out and problem in out, out
    assert len(out.splitlines()) <= 8, out  # not the schema: a few lines
    assert not (tmp_path / "results").exists()
