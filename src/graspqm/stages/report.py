"""The report stages (``workflow/rules/report.smk``): the figures and run summary, the grasp pictures,
plan vs execution."""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import pandas as pd
from ..errors import InputError
from ..grasp_figures import cluster_categories, contact_sheet, physics_frames, pick_examples, render_examples
from ..hands import load_hand
from ..io import atomic_dir, read_csv, read_parquet, scratch_dir, write_text
from ..labels import CATEGORIES, SEVEN
from ..objects import ObjectFiles, load_object
from ..realised import family_table, metric_success_auc, plan_vs_execution, preshape_labels
from ..report import (plot_confusion_matrices, plot_correlation, plot_failure_modes, plot_label_counts,
                      plot_metric_auc, plot_metric_distributions, plot_paper_comparison, plot_success_rates,
                      read_confusion, require)
from ..summary import run_summary, write_run_summary
from ..tables import markdown_table

log = logging.getLogger(__name__)


#: Output names :func:`run_plot_figures` knows, and the inputs each needs.
FIGURES: dict[str, tuple[str, ...]] = {
    "distributions": ("datasets",),
    "correlation": ("correlations",),
    "label_counts": ("datasets",),
    "failure_modes": ("executions",),
    "confusion": ("confusions",),
    "table1": ("table1",),
    "table2": ("table2",),
    "success_rates": ("executions",),
    "run_summary_csv": ("candidates_summaries", "executions", "datasets"),
    "run_summary_md": ("candidates_summaries", "executions", "datasets"),
    "run_summary_html": ("candidates_summaries", "executions", "datasets"),
}


# ----------------------------------------------------------------------------- plot_figures


def _read_parquet(path, columns=None) -> pd.DataFrame:
    """The table, or those of ``columns`` it has; an unreadable file is an InputError naming it."""
    if columns is not None:
        import pyarrow.parquet as pq

        try:
            have = set(pq.read_schema(path).names)
        except Exception:  # missing or corrupt: read_parquet says which, naming the file
            return read_parquet(path)
        columns = [c for c in columns if c in have]
    return read_parquet(path, columns)


def concat_tables(paths: Sequence[str | os.PathLike], columns: Sequence[str] | None = None,
                  unique: Sequence[str] | None = None) -> pd.DataFrame:
    """Read and concatenate Parquet tables; drop repeated rows by ``unique`` columns (a combined dataset
    repeats the per-hand ones)."""
    frames = [_read_parquet(p, columns) for p in paths]
    if not frames:
        return pd.DataFrame(columns=list(columns or []))
    df = pd.concat(frames, ignore_index=True)
    if unique:
        keys = [c for c in unique if c in df.columns]
        if keys:
            df = df.drop_duplicates(keys, ignore_index=True)
    return df


EXECUTION_KEY = ("grasp_id", "trial", "stable_pose", "weight_variant")


def read_candidate_summaries(paths: Sequence[str | os.PathLike]) -> pd.DataFrame:
    """Concatenate ``results/{hand}/{object}/candidates_summary.parquet`` tables; hand and object come from
    the table's columns, else from the path."""
    frames = []
    for p in paths:
        df = _read_parquet(p)
        require(df, ["reason", "count"], str(p))
        if "hand" not in df.columns:
            df = df.assign(hand=Path(p).parent.parent.name)
        if "object" not in df.columns:
            df = df.assign(object=Path(p).parent.name)
        if "family" in df.columns:  # per-family rows break the totals down; the totals are family "all"
            df = df[(df["family"] == "all") & ~df["reason"].isin(["lines_redrawn", "retired"])]
        frames.append(df[["hand", "object", "reason", "count"]])
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=["hand", "object", "reason",
                                                                                     "count"])


def _correlation_of(path) -> tuple[str, pd.DataFrame]:
    """(hand, matrix) from ``results/{hand}/metric_correlation.parquet`` (or a CSV with the index first)."""
    p = Path(path)
    if p.suffix == ".csv":
        df = read_csv(p, index_col=0)
    else:
        df = _read_parquet(p)
        # Parquet may keep the index as a column: put the metric names back as the index
        if list(df.index) != list(df.columns):
            name_col = next((c for c in df.columns if not pd.api.types.is_numeric_dtype(df[c])), None)
            if name_col is not None:
                df = df.set_index(name_col)
                df.index.name = None
    return p.parent.name, df


def _confusion_title(path) -> str:
    parts = Path(path).parent.parts
    if "models" in parts:
        parts = parts[parts.index("models") + 1:]
        return "/".join(parts[-5:]) or Path(path).stem
    return Path(path).stem.removeprefix("confusion_").replace("_", " ")


def run_plot_figures(inputs: Mapping[str, Sequence[str | os.PathLike]],
                  outputs: Mapping[str, str | os.PathLike]) -> dict[str, Path]:
    """Workflow entry (``plot_figures``): make every output named in ``outputs`` from the named input file lists.

    Parameters
    ----------
    inputs : mapping
        ``datasets`` (per-hand datasets), ``correlations``
        (``results/{hand}/metric_correlation.parquet``), ``executions``, ``confusions``
        (``.../confusion.csv``), ``table1``, ``table2`` (CSV), ``candidates_summaries``.
        Each a list of paths (a single path is accepted).
    outputs : mapping
        Keys of :data:`FIGURES` -> paths. Unknown keys raise.

    Returns
    -------
    dict of str -> Path
    """
    unknown = sorted(set(outputs) - set(FIGURES))
    if unknown:
        raise InputError(None, f"unknown output(s) {unknown}; known: {sorted(FIGURES)}", key="output")
    ins = {k: [v] if isinstance(v, (str, os.PathLike)) else list(v) for k, v in inputs.items()}
    for name in outputs:
        missing = [k for k in FIGURES[name] if k not in ins]
        if missing:
            raise InputError(None, f"output {name!r} needs input(s) {missing}", key="input")
    cache: dict[str, object] = {}

    def datasets() -> pd.DataFrame:
        if "datasets" not in cache:
            cache["datasets"] = concat_tables(ins["datasets"], unique=EXECUTION_KEY)
        return cache["datasets"]

    def executions() -> pd.DataFrame:
        if "executions" not in cache:
            cache["executions"] = concat_tables(
                ins["executions"], columns=[*EXECUTION_KEY, "hand", "object", "outcome", "failure_mode"],
                unique=EXECUTION_KEY)
        return cache["executions"]

    done: dict[str, Path] = {}
    for name, out in outputs.items():
        log.info("making %s -> %s", name, out)
        if name == "distributions":
            done[name] = plot_metric_distributions(datasets(), out, source="datasets")
        elif name == "correlation":
            done[name] = plot_correlation(dict(_correlation_of(p) for p in ins["correlations"]), out)
        elif name == "label_counts":
            done[name] = plot_label_counts(datasets(), out, source="datasets")
        elif name == "failure_modes":
            done[name] = plot_failure_modes(executions(), out)
        elif name == "confusion":
            # an empty file stands for "no model of that kind ran" (too little data)
            done[name] = plot_confusion_matrices({_confusion_title(p): read_confusion(p) for p in ins["confusions"]
                                                  if Path(p).stat().st_size > 0}, out)
        elif name in ("table1", "table2"):
            tables = [read_csv(p) for p in ins[name]]
            title = {"table1": "Table I: one metric as the feature (Barrett)",
                     "table2": "Table II: all seven metrics, both hands"}[name]
            done[name] = plot_paper_comparison(pd.concat(tables, ignore_index=True), out, title=title,
                                               source=", ".join(map(str, ins[name])))
        elif name == "success_rates":
            done[name] = plot_success_rates(executions(), out)
        elif name in ("run_summary_csv", "run_summary_md", "run_summary_html"):
            if "summary" not in cache:
                ds = {Path(p).stem: _read_parquet(p) for p in ins["datasets"]}
                s = run_summary(read_candidate_summaries(ins["candidates_summaries"]), executions(), ds)
                cache["summary"] = s
                log.info("run summary\n%s", s.markdown())
            s = cache["summary"]
            write_run_summary(s, csv=out if name == "run_summary_csv" else None,
                              md=out if name == "run_summary_md" else None,
                              html=out if name == "run_summary_html" else None)
            done[name] = Path(out)
    return done


# ----------------------------------------------------------------------------- render_grasps


def object_folder(path: str | os.PathLike) -> Path:
    """A stage folder ``results/objects/{object}/`` from itself or from a file in it."""
    p = Path(path)
    return p if p.is_dir() else p.parent


def run_render_grasps(hand_sidecar: str | os.PathLike, candidates: Sequence[str | os.PathLike],
                         objects: Sequence[str | os.PathLike | ObjectFiles], datasets: Sequence[str | os.PathLike],
                         out_dir: str | os.PathLike, sheet: str | os.PathLike | None = None,
                         n_per_category: int = 2, seed: int = 0, size: int = 320,
                         gif: str | os.PathLike | None = None, frames_dir: str | os.PathLike | None = None,
                         lift_height: float = 0.15) -> pd.DataFrame:
    """Workflow entry (``render_grasps``): render a few Robust, Fragile and Futile candidates per object of one hand, and their contact sheet.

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
        files = o if isinstance(o, ObjectFiles) else ObjectFiles.in_folder(object_folder(o))
        name = files.folder_name
        if name in wanted or (gif is not None and name not in models):
            models[name] = load_object(files)
    meshes = {k: m.mesh for k, m in models.items() if k in wanted}
    log.info("%s: rendering %d examples over %d objects", hand.name, len(examples), len(wanted))
    with atomic_dir(out_dir) as tmp:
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
        with atomic_dir(frames_dir) if frames_dir is not None else scratch_dir() as tmp:
            physics_frames(hand, models[name], cands[cands["object"] == name], cats, tmp, gif,
                           protocol={"lift_height": lift_height}, every_steps=36, size=max(size, 360), seed=seed)
    return final


# ----------------------------------------------------------------------------- compare_plan_and_execution


def run_compare_plan_and_execution(realised_paths, metrics_paths, tables: dict, figure, log=None,
                                   datasets_paths=(), candidates_paths=(), summaries_paths=(), hands_paths=()) -> dict:
    """Workflow entry: the plan-vs-execution table, the planned-vs-realised metric AUCs and the
    label shares per preshape value of the study.

    ``tables``: ``plan_csv``, ``plan_md``, ``auc_csv``, ``auc_md`` (and ``preshape_md``
    with ``datasets_paths`` and ``candidates_paths``) -> paths; ``figure``: the AUC figure.
    """
    log = log or logging.getLogger(__name__)
    realised = pd.concat([with_hand(read_parquet(p), p) for p in realised_paths], ignore_index=True)
    planned = pd.concat([read_parquet(p, columns=["grasp_id", *SEVEN, "force_closure"]) for p in metrics_paths],
                        ignore_index=True)
    plan = plan_vs_execution(realised, planned)
    auc = metric_success_auc(realised, planned)
    plan.to_csv(tables["plan_csv"], index=False)
    auc.to_csv(tables["auc_csv"], index=False)
    write_text("Plan and execution, nominal executions (results/{hand}/{object}/metrics_realised.parquet)\n\n"
               + markdown_table(plan.round(3)) + "\n", tables["plan_md"])
    write_text("ROC AUC of each metric alone against stable, nominal executions: planned vs realised grasp\n\n"
               + markdown_table(auc.round(3)) + "\n", tables["auc_md"])
    plot_metric_auc(auc, figure)
    log.info("plan vs execution\n%s", plan.to_string())
    out = {"plan": plan, "auc": auc}
    if "preshape_md" in tables:
        ds = pd.concat([read_parquet(p, columns=["grasp_id", "hand", "category"]) for p in datasets_paths],
                       ignore_index=True)
        cands = pd.concat([read_parquet(p) for p in candidates_paths], ignore_index=True)
        out["preshape"] = pre = preshape_labels(ds, cands)
        write_text("Label shares of the clusters per preshape value (angles in degrees)\n\n"
                   + markdown_table(pre.round(3)) + "\n", tables["preshape_md"])
        log.info("labels per preshape value\n%s", pre.to_string())
    if "families_md" in tables:
        ds = pd.concat([read_parquet(p, columns=["grasp_id", "hand", "weight_variant", "binary", "category"])
                        for p in datasets_paths], ignore_index=True)
        cands = pd.concat([read_parquet(p) for p in candidates_paths], ignore_index=True)
        summ = pd.concat([read_parquet(p).assign(hand=Path(p).parent.parent.name) for p in summaries_paths],
                         ignore_index=True) if summaries_paths else None
        palms = {}
        for p in hands_paths:
            h = json.loads(Path(p).read_text())
            palms[h["name"]] = (h["palm_link"], tuple(h.get("palm_side_links", [h["palm_link"]])))
        out["families"] = fam = family_table(cands, ds, summ, palms)
        fam.to_csv(tables["families_csv"], index=False)
        write_text("Grasp families per hand: candidates, acceptance of the family's attempts, palm contact (any "
                   "palm-side link; the palm link itself), "
                   "contacts within 30 deg of antipodal, voting executions, success rate (all; candidates within and "
                   "beyond 30 deg of antipodal) and cluster label shares "
                   "(docs/candidates.md, Grasp families)\n\n" + markdown_table(fam.round(3)) + "\n",
                   tables["families_md"])
        log.info("grasp families\n%s", fam.to_string())
    return out


def with_hand(df: pd.DataFrame, path) -> pd.DataFrame:
    """The hand of a ``results/{hand}/{object}/metrics_realised.parquet`` table, from its grasp ids."""
    df = df.copy()
    df.insert(0, "hand", [g.split(":", 1)[0] for g in df["grasp_id"]] if len(df) else pd.Series(dtype=object))
    return df
