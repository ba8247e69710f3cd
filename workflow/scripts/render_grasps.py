"""Render example candidates of one hand, coloured by category, with a contact sheet; optionally the
nominal execution of one Robust candidate as PNG frames and an animated GIF.

Inputs: sidecar (hand.yaml), candidates (list), objects, meshes, convex (lists of results/objects/{object}/
properties.json, mesh.obj and convex_parts.obj, in one object order), datasets (list). Params: n_per_category, seed, size, lift_height (m). Outputs: examples (directory),
sheet (PNG); optional gif and frames (directory).
"""

from graspqm.logs import setup_logging
from graspqm.objects import ObjectFiles
from graspqm.stages.report import run_render_grasps

sm = snakemake  # noqa: F821 (snakemake injects the object)
setup_logging(sm.log[0])


def paths(x):
    return [x] if isinstance(x, str) else list(x)  # a single named input is a plain string


objects = [ObjectFiles(p, m, c) for p, m, c in
           zip(paths(sm.input.objects), paths(sm.input.meshes), paths(sm.input.convex), strict=True)]
run_render_grasps(
    sm.input.sidecar, paths(sm.input.candidates), objects, paths(sm.input.datasets),
    sm.output.examples, sm.output.sheet,
    n_per_category=int(sm.params.n_per_category), seed=int(sm.params.seed), size=int(sm.params.get("size", 320)),
    gif=sm.output.get("gif"), frames_dir=sm.output.get("frames"),
    lift_height=float(sm.params.get("lift_height", 0.15)),
)
