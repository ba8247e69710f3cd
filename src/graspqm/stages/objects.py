"""The objects stage (``workflow/rules/objects.smk``): one object's mesh, convex parts and properties."""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..convex import convex_decomposition, convex_parts_text
from ..errors import InputError
from ..io import write_json, write_text
from ..objects import CONVEX_FILE, MESH_FILE, PROPERTIES_FILE, ObjectProperties, load_mesh, obj_text, prepare_object

LOG = logging.getLogger(__name__)


def run_prepare_object(
    mesh_path: str | os.PathLike,
    out_dir: str | os.PathLike,
    *,
    name: str | None = None,
    scale: float = 1.0,
    variants: Mapping[str, Mapping[str, float]] | None = None,
    friction: float = 0.5,
    stable_pose_floor: float = 0.05,
    max_stable_poses: int = 6,
    stable_pose_merge_deg: float = 15.0,
    keep_upright_pose: bool = True,
    convex: Mapping[str, Any] | None = None,
    cache_dir: str | os.PathLike | None = None,
    mesh_out: str | os.PathLike | None = None,
    convex_out: str | os.PathLike | None = None,
    properties_out: str | os.PathLike | None = None,
    allow_any_size: bool = False,
    log: logging.Logger | None = None,
) -> ObjectProperties:
    """The objects stage for one object: write mesh, convex parts and properties.

    Writes ``mesh.obj``, ``convex_parts.obj`` and ``properties.json`` into ``out_dir``
    (each atomically; ``*_out`` override single paths). Arguments as in
    :func:`prepare_object`, plus ``convex`` (overrides of :data:`graspqm.convex.DEFAULT_CONVEX`) and
    ``cache_dir`` (decomposition cache, e.g. ``results/.cache/convex``).
    """
    log = log or LOG
    out = Path(out_dir)
    t0 = time.perf_counter()
    mesh = load_mesh(mesh_path, scale, allow_any_size)
    t_load = time.perf_counter() - t0
    flags = mesh.metadata["graspqm"]
    log.info(
        "%s: %d vertices, %d faces, extents %s mm, watertight=%s repaired=%s, %d warnings%s (%.2f s)",
        mesh_path, len(mesh.vertices), len(mesh.faces), np.round(mesh.extents * 1000, 1).tolist(),
        flags["watertight"], flags["repaired"], len(flags["warnings"]),
        f" ({', '.join(flags['warnings'])})" if flags["warnings"] else "", t_load,
    )
    t1 = time.perf_counter()
    mesh, props = prepare_object(
        mesh_path, name=name, scale=scale, variants=variants, friction=friction,
        stable_pose_floor=stable_pose_floor, max_stable_poses=max_stable_poses,
        stable_pose_merge_deg=stable_pose_merge_deg, keep_upright_pose=keep_upright_pose, mesh=mesh,
    )
    t_props = time.perf_counter() - t1
    log.info(
        "%s: volume %.1f cm^3, rho %.1f mm, %d variants (%s), %d stable poses covering %.2f "
        "of the raw probability (%.2f s)",
        props.name, props.volume * 1e6, props.rho * 1000, len(props.variants),
        ", ".join(f"{v.name} {v.mass * 1000:.0f} g" for v in props.variants.values()),
        len(props.stable_poses), props.stable_pose_coverage, t_props,
    )
    try:
        dec = convex_decomposition(mesh, convex, cache_dir)
    except InputError as e:
        raise InputError(mesh_path, e.problem, key=e.key) from None
    props.convex = {
        "method": dec.method,
        "n_parts": len(dec.parts),
        "n_vertices": dec.n_vertices,
        "max_vertices_per_part": dec.max_vertices_per_part,
        "hausdorff_mm": dec.hausdorff["hausdorff"] * 1000.0,
        "mesh_to_parts_mm": dec.hausdorff["mesh_to_parts"] * 1000.0,
        "parts_to_mesh_mm": dec.hausdorff["parts_to_mesh"] * 1000.0,
        "volume": dec.volume,
        "threshold": dec.threshold,
        "tries": dec.tries,
        "params": dict(dec.params),
        "cache_key": dec.cache_key,
    }
    log.info(
        "%s: %d convex parts by %s%s, %d vertices (at most %d per part), %.2f mm from the mesh "
        "(Hausdorff), parts volume %.2f x mesh volume (%.2f s)",
        props.name, len(dec.parts), dec.method, " (cached)" if dec.from_cache else "", dec.n_vertices,
        dec.max_vertices_per_part, props.convex["hausdorff_mm"], dec.volume / props.volume, dec.seconds,
    )
    if props.convex["hausdorff_mm"] > dec.params["max_hausdorff_mm"]:
        log.warning(
            "%s: convex parts are %.2f mm from the mesh (Hausdorff), above the bound of %.2f mm "
            "(object_prep.convex.max_hausdorff_mm) after %d coacd runs: the physics collides "
            "with a shape this far from the planned surface",
            props.name, props.convex["hausdorff_mm"], dec.params["max_hausdorff_mm"], len(dec.tries),
        )
    write_text(obj_text(mesh), mesh_out or out / MESH_FILE)
    write_text(convex_parts_text(dec.parts), convex_out or out / CONVEX_FILE)
    write_json(props.to_dict(), properties_out or out / PROPERTIES_FILE)
    log.info("%s: written to %s in %.2f s total", props.name, out, time.perf_counter() - t0)
    return props
