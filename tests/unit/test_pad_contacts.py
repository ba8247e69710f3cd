"""benchmarks/pad_contacts.py: whether a planned contact lies on a face of its link or on its rim."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd

from graspqm.hands import load_hand
from graspqm.kinematics import fk

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("pad_contacts", REPO / "benchmarks/pad_contacts.py")
pc = importlib.util.module_from_spec(spec)
spec.loader.exec_module(pc)


def _cand(gid, family, links, points, normals, q):
    return {"grasp_id": gid, "family": family, "px": 0.0, "py": 0.0, "pz": 0.0, "qx": 0.0, "qy": 0.0, "qz": 0.0,
            "qw": 1.0, "contact_links": links, "contact_points": list(np.ravel(points)),
            "contact_normals": list(np.ravel(normals)), "n_contacts": len(links), "q_final": q}


def test_a_contact_mid_pad_is_on_a_face_and_one_at_the_tip_edge_is_on_the_rim():
    jaw = load_hand(REPO / "config/hands/parallel_jaw/hand.yaml")
    q = [0.02, 0.02]
    frames = fk(jaw, np.array([q]))
    # the jaw's fingertip box spans x 0..10 mm, y -10..10 mm, z 34..54 mm in each finger's frame;
    # its inner face is x = 0 (the right finger) or x = 0 mirrored (the left one)
    def palm(link, x):
        T = frames[link][0]
        return T[:3, :3] @ np.asarray(x) + T[:3, 3]
    mid = [palm("pj_finger_right", [0.0, 0.0, 0.044]), palm("pj_finger_left", [0.0, 0.0, 0.044])]
    edge = [palm("pj_finger_right", [0.0, 0.01, 0.054]), palm("pj_finger_left", [0.0, 0.0, 0.044])]
    inward = [[-1.0, 0, 0], [1.0, 0, 0]]  # the right pad at +x presses toward -x
    links = ["pj_finger_right", "pj_finger_left"]
    cands = pd.DataFrame([_cand("mid", "antipodal", links, mid, inward, q),
                          _cand("edge", "antipodal", links, edge, [[-0.7, 0.7, 0], [1.0, 0, 0]], q)])
    rows = pc.contact_rows(jaw, cands, 5e-4).set_index(["grasp_id", "link"])
    assert not rows.loc[("mid", "pj_finger_right"), "rim"] and rows.loc[("mid", "pj_finger_right"), "planes"] == 1
    assert rows.loc[("edge", "pj_finger_right"), "rim"] and rows.loc[("edge", "pj_finger_right"), "planes"] == 3
    assert not rows.loc[("edge", "pj_finger_left"), "rim"]
    (t,) = pc.table("parallel_jaw", cands, pc.contact_rows(jaw, cands, 5e-4))
    # the flush pair is antipodal, the one whose right contact leans 45 deg on the tip's corner is not
    assert t["candidates"] == 2 and t["on_rim"] == 0.25 and t["within_30deg"] == 0.5
    assert t["within_30deg_with_rim_contact"] == 0.0 and t["within_30deg_without"] == 1.0
