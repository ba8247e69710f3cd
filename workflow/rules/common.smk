# Input functions, helpers and wildcard constraints. Nothing here runs a job.
import hashlib
import json
import math
import re
from pathlib import Path

from graspqm.learning.experiments import group_specs, study_specs
from graspqm.tables import CONFUSIONS
from graspqm.tracking import tracking_uri

REPO = Path(workflow.basedir)

HANDS = list(config["hands"])
# Datasets: one per hand, plus those the config pools (default: "combined" over every hand).
DATASETS = {h: [h] for h in HANDS}
DATASETS.update(config["datasets"] or ({"combined": HANDS} if len(HANDS) > 1 else {}))
OBJECTS = sorted({o for h in HANDS for o in config["hands"][h]["objects"]})


# Model selection: the study's experiments, grouped into one job per (dataset, scheme, features).
TABLE1_DATASET = "barrett" if "barrett" in HANDS else HANDS[0]
TABLE2_DATASET = "combined" if "combined" in DATASETS else HANDS[0]
_M = config["models"]
MODEL_JOBS = group_specs(
    study_specs(
        table1_dataset=_M["table1_dataset"] or TABLE1_DATASET,
        table2_dataset=_M["table2_dataset"] or TABLE2_DATASET,
        beyond_datasets=_M["beyond_datasets"] if _M["beyond_datasets"] is not None else list(DATASETS),
        grids=_M["grids"],
        paper_splits=_M["paper_splits"],
        beyond_classifiers=_M["beyond_classifiers"],
        beyond_feature_sets=_M["beyond_feature_sets"],
        logo_classifiers=_M["logo_classifiers"],
        max_train_rows=_M["max_train_rows"],
    )
)
MLFLOW_URI = tracking_uri("results")

# The report's figures (graspqm.stages.report.FIGURES keys -> files).
FIGURES = {
    "distributions": "results/figures/metric_distributions.png",
    "correlation": "results/figures/metric_correlation.png",
    "label_counts": "results/figures/label_counts.png",
    "failure_modes": "results/figures/failure_modes.png",
    "success_rates": "results/figures/success_rates.png",
    "confusion": "results/figures/confusion_matrices.png",
    "table1": "results/figures/table1_vs_paper.png",
    "table2": "results/figures/table2_vs_paper.png",
}


# Cluster sizes of the heavy rules (threads 1 each: every library call is single-threaded), from
# `benchmarks/suggest_resources.py` over the benchmark files (docs/scaling.md): memory 1.5 x the
# largest measured RSS, rounded up to 256 MB; runtime (minutes) 3 x the longest job, at least 10.
# A profile's set-resources overrides them for one cluster.
RESOURCES = {
    "prepare_object": {"mem_mb": 512, "runtime": 10},
    "sample_candidates": {"mem_mb": 512, "runtime": 10},
    "compute_metrics": {"mem_mb": 512, "runtime": 10},
    "simulate_shard": {"mem_mb": 512},
    "select_models": {"mem_mb": 768, "runtime": 10},
    "render_grasps": {"mem_mb": 512, "runtime": 10},
}
# Wall seconds of one execution in the worst measured case, every execution running physics
# (the slowest pair of benchmarks/results/simulation.md: 34,380 executions/h/core); a shard's
# runtime is twice its executions at this rate plus 10 minutes for start-up and the queue's slack.
SHARD_SECONDS_PER_EXECUTION = 0.105


def _alternatives(names):
    return "|".join(re.escape(n) for n in names) or "^$"


wildcard_constraints:
    hand=_alternatives(HANDS),
    object=_alternatives(OBJECTS),
    dataset=_alternatives(DATASETS),
    scheme=r"[a-z0-9_]+",
    features=r"[A-Za-z0-9_]+",
    shard=r"\d+",
    n=r"\d+",


def canonical(value):
    """A config value with its mappings' keys sorted: params compare by their text, so a config
    that only orders its keys differently must not rerun anything."""
    return json.loads(json.dumps(value, sort_keys=True))


def repo_path(p):
    """A config path as the workflow opens it (graspqm.configcheck.config_path: absolute, the working
    directory, the repo, or ``pybullet_data://<file>``)."""
    return config_path(p, REPO)


def objects_of(hand):
    """Objects a hand is tried on, in config order."""
    return list(config["hands"][hand]["objects"])


def object_config(wildcards):
    """The object's config entry (scale, variants, friction): a params value, so editing it reruns only that object."""
    entry = dict(config["objects"][wildcards.object])
    entry.pop("mesh", None)
    return canonical(entry)


def object_mesh(wildcards):
    return repo_path(config["objects"][wildcards.object]["mesh"])


def weight_variants(wildcards):
    """The weight variants a hand is tried with on an object (config hands.<hand>.objects.<object>)."""
    return list(config["hands"][wildcards.hand]["objects"][wildcards.object])


def candidates_of(hand):
    """The candidates section, with the hand's own overrides (hands.<hand>.candidates) on top."""
    return canonical({**config["candidates"], **config["hands"][hand]["candidates"]})


def hand_object_files(name):
    """Input function: the prepared-object file ``name`` (properties.json, mesh.obj or convex_parts.obj)
    of every object the hand is tried on, in config order (one order for the three)."""
    return lambda wildcards: expand("results/objects/{object}/" + name, object=objects_of(wildcards.hand))


def candidate_params(wildcards):
    # the antipodal pair test uses the metrics' friction coefficient (one mu for plan and metrics)
    return {**candidates_of(wildcards.hand), "pair_mu": config["metrics"]["mu"]}


def metrics_of_hand(wildcards):
    """Raw metrics of every object the hand is tried on (thresholds are per hand)."""
    return expand("results/{hand}/{object}/metrics.parquet", hand=wildcards.hand, object=objects_of(wildcards.hand))


def pairs_of_dataset(dataset, pattern):
    """``pattern`` expanded over every (hand, object) pair of a dataset's hands."""
    return [pattern.format(hand=h, object=o) for h in DATASETS[dataset] for o in objects_of(h)]


def executions_bound(hand, obj):
    """Planned executions of a hand x object, known before any job runs: every accepted candidate in
    every kept stable pose and weight variant, times the draws it takes to reach min_votes when nothing
    is excluded (at least pose_noise.samples); redraws for excluded trials come on top (docs/scaling.md)."""
    pert = config["simulation"]["perturbations"]
    n_variants = len(config["hands"][hand]["objects"][obj])
    draws = max(pert["pose_noise"]["samples"], math.ceil(pert["min_votes"] / n_variants))
    return candidates_of(hand)["n_accepted"] * config["object_prep"]["max_stable_poses"] * n_variants * draws


def n_shards(hand, obj):
    """Shards of a hand x object: simulation.shards if set, else enough for simulation.executions_per_shard."""
    sim = config["simulation"]
    if sim["shards"] is not None:
        return int(sim["shards"])
    return max(1, math.ceil(executions_bound(hand, obj) / sim["executions_per_shard"]))


def shards_of(wildcards):
    """Shard files of a hand x object: candidate k goes to shard k mod n, so no checkpoint is needed."""
    n = n_shards(wildcards.hand, wildcards.object)
    return expand(
        "results/{hand}/{object}/executions/{shard}-of-{n}.parquet",
        hand=wildcards.hand,
        object=wildcards.object,
        shard=range(n),
        n=n,
    )


def shard_runtime(wildcards):
    """Minutes a shard may run (its cluster job's time limit): see SHARD_SECONDS_PER_EXECUTION."""
    n = int(wildcards.n)
    per_shard = math.ceil(executions_bound(wildcards.hand, wildcards.object) / n)
    return 10 + math.ceil(2 * per_shard * SHARD_SECONDS_PER_EXECUTION / 60)


def hand_sidecar(wildcards):
    return repo_path(config["hands"][wildcards.hand]["sidecar"])


def hand_files(wildcards):
    """Every file of the hand's folder (URDF, meshes, sidecar): editing any of them reruns the hand's jobs."""
    folder = Path(hand_sidecar(wildcards)).parent
    return sorted(str(f) for f in folder.rglob("*") if f.is_file())


def upstream_config_digest():
    """Digest of the config that made the datasets (everything but the models section), logged with
    every model run; the models section is left out so that editing one grid reruns only its jobs."""
    upstream = {k: v for k, v in config.items() if k not in ("models", "report")}
    return hashlib.sha256(json.dumps(upstream, sort_keys=True, default=str).encode()).hexdigest()[:12]


def model_job_specs(wildcards):
    """The experiments of one model job, as plain dicts (params: a grid edit reruns only its jobs)."""
    return canonical([s.to_dict() for s in MODEL_JOBS[(wildcards.dataset, wildcards.scheme, wildcards.features)]])


def model_results():
    return [f"results/models/{d}/{s}/{f}/results.parquet" for (d, s, f) in MODEL_JOBS]


def all_targets():
    targets = expand("results/objects/{object}/properties.json", object=OBJECTS)
    targets += expand("results/hands/{hand}/hand.json", hand=HANDS)
    targets += expand("results/datasets/{dataset}.parquet", dataset=DATASETS)
    targets += ["results/tables/table1.md", "results/tables/table2.md", "results/tables/summary.md"]
    targets += list(FIGURES.values()) + ["results/tables/run_summary.md"]
    targets += ["results/tables/plan_vs_execution.md", "results/figures/metric_success_auc.png"]
    targets += ["results/tables/label_sensitivity.md"]
    targets += expand("results/figures/grasps_{hand}.png", hand=HANDS)
    targets += [f"results/figures/execution_{HANDS[0]}.gif"]
    return targets


def all_pairs(pattern):
    """``pattern`` expanded over every (hand, object) pair of the study."""
    return [pattern.format(hand=h, object=o) for h in HANDS for o in objects_of(h)]
