"""The hands stage (``workflow/rules/hands.smk``): check a hand and write its summary."""

from __future__ import annotations

import logging
import os

from ..errors import InputError
from ..hand_summary import hand_summary, inertia_warnings, pybullet_joint_indices
from ..hands import joint_caps, load_hand
from ..io import write_json


def run_check_hand(sidecar: str | os.PathLike, out_json: str | os.PathLike,
                   log: logging.Logger | None = None) -> dict:
    """Workflow entry: load and check a hand, load it in pybullet, write ``hand.json``.

    Parameters
    ----------
    sidecar : the hand's ``hand.yaml``
    out_json : ``results/hands/{hand}/hand.json`` (written atomically)
    log : logger for progress (default: this module's)

    Returns
    -------
    dict
        The summary written (:func:`hand_summary` plus ``pybullet_joint_index``).
    """
    log = log or logging.getLogger(__name__)
    model = load_hand(sidecar)
    summary = hand_summary(model)
    idx = pybullet_joint_indices(model.urdf_path)
    missing = [n for n in model.joint_names if n not in idx]
    if missing:
        raise InputError(model.urdf_path, f"pybullet does not see joints {missing}", "joint")
    summary["pybullet_joint_index"] = idx
    caps, _ = joint_caps(model)  # warns where the sidecar's max_effort overrules the URDF's effort
    summary["force_caps"] = dict(zip(model.joint_names, [float(c) for c in caps]))
    summary["warnings"] = inertia_warnings(model)
    for w in summary["warnings"]:
        log.warning("%s: %s", model.urdf_path, w)
    log.info("hand %s: %d movable joints, %d DOFs (%s), %d links, %.3f kg, closing %s",
             model.name, model.n_q, model.n_a, ", ".join(f"{d.name}:{d.role}" for d in model.dofs),
             len(model.link_names), model.total_mass, model.closing.strategy)
    for j, (lo, hi) in zip(model.joint_names, model.limits):
        log.info("  joint %s [%.4f, %.4f]", j, lo, hi)
    write_json(summary, out_json)
    log.info("wrote %s", out_json)
    return summary
