"""Prepare one object: normalised mesh, convex parts and properties.json (results/objects/{object}/)."""

from pathlib import Path

from graspqm.logs import setup_logging
from graspqm.stages.objects import run_prepare_object

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
obj, prep, out = snakemake.params.object, snakemake.params.prep, snakemake.output  # noqa: F821
run_prepare_object(
    snakemake.input.mesh,  # noqa: F821
    Path(out.properties).parent,
    name=snakemake.wildcards.object,  # noqa: F821
    scale=obj["scale"],
    variants=obj["variants"],
    friction=obj["friction"],
    stable_pose_floor=prep["stable_pose_floor"],
    max_stable_poses=prep["max_stable_poses"],
    stable_pose_merge_deg=prep.get("stable_pose_merge_deg", 15.0),
    keep_upright_pose=prep.get("keep_upright_pose", True),
    convex=prep.get("convex"),
    cache_dir=prep["cache_dir"],
    mesh_out=out.mesh,
    convex_out=out.convex,
    properties_out=out.properties,
    allow_any_size=obj.get("allow_any_size", False),
    log=log,
)
