"""The report's grasp pictures from the stage files: example candidates, contact sheets, an execution.

:func:`graspqm.stages.report.run_render_grasps` (the ``render_grasps`` rule) picks a few Robust, Fragile
and Futile candidates per object of one hand (:func:`pick_examples`), renders each
with :mod:`graspqm.render`, draws a contact sheet per hand (:func:`contact_sheet`)
and records one real pybullet execution of a Robust candidate as frames and an
animated GIF (:func:`physics_frames`).
"""

from __future__ import annotations

import contextlib
import logging
import os
from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd

from .errors import InputError
from .labels import CATEGORIES
from .palette import CATEGORY_COLOURS
from .render import POSE_COLUMNS, Camera, FrameRecorder, GraspScene, candidate_pose, render_grasp, save_png
from .report import save_figure, style
from .rng import stream
from .simulation import Protocol, World
from .simulation.execute import Trial, execute

log = logging.getLogger(__name__)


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


# ----------------------------------------------------------------------------- executions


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
