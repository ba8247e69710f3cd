"""graspqm.realised: the realised grasp beside the plan, and its metrics from the planned metrics' code."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from graspqm.errors import InputError
from graspqm.metrics import SEVEN
from graspqm.realised import (
    compare_to_plan,
    family_table,
    metric_success_auc,
    plan_vs_execution,
    realised_candidates,
    realised_metrics,
)


def _candidates():
    """Two planned grasps of a unit-ish sphere: three contacts at 120 deg, and two antipodal ones."""
    r = 0.05
    ang = np.radians([0, 120, 240])
    p3 = np.column_stack((r * np.cos(ang), r * np.sin(ang), np.zeros(3)))
    p2 = np.array([[r, 0, 0], [-r, 0, 0]])
    rows = []
    for k, (pts, links) in enumerate(((p3, ["a", "b", "c"]), (p2, ["a", "b"]))):
        rows.append(dict(grasp_id=f"h:o:{k:05d}", candidate=k, px=0.0, py=0.0, pz=0.2, qx=0.0, qy=0.0, qz=0.0, qw=1.0,
                         q_final=[0.1, 0.2], n_contacts=len(pts), contact_points=pts.ravel().tolist(),
                         contact_normals=(-pts / r).ravel().tolist(), contact_links=links))
    return pd.DataFrame(rows)


def _executions(cands, shift=np.zeros(3), drop_link=False):
    rows = []
    for c in cands.itertuples():
        pts = np.asarray(c.contact_points).reshape(-1, 3) + shift
        links = list(c.contact_links)
        nrm = np.asarray(c.contact_normals).reshape(-1, 3)
        if drop_link:
            pts, nrm, links = pts[1:], nrm[1:], links[1:]
        for trial, nominal in ((0, True), (1, False)):
            rows.append(dict(grasp_id=c.grasp_id, trial=trial, nominal=nominal, stable_pose=0, weight_variant="w",
                             outcome="stable" if c.candidate == 0 else "unstable", contacts_at_lift=len(links),
                             closing_shift_mm=1000 * float(np.linalg.norm(shift)), realised_links=links,
                             realised_points=pts.ravel().tolist(), realised_normals=nrm.ravel().tolist(),
                             realised_q=[0.1, 0.2]))
    return pd.DataFrame(rows)


def test_contacts_where_planned_follow_the_plan():
    cands = _candidates()
    cmp = compare_to_plan(_executions(cands), cands)
    assert cmp["same_links"].all() and cmp["follows_plan"].all()
    np.testing.assert_allclose(cmp["max_offset_mm"], 0.0, atol=1e-9)


def test_an_offset_beyond_the_tolerance_or_a_lost_link_breaks_the_match():
    cands = _candidates()
    moved = compare_to_plan(_executions(cands, shift=np.array([0.004, 0.003, 0.0])), cands)  # 5.0 mm
    np.testing.assert_allclose(moved["max_offset_mm"], 5.0, rtol=1e-9)
    assert moved["same_links"].all()
    assert not compare_to_plan(_executions(cands, shift=np.array([0.006, 0.0, 0.0])), cands)["follows_plan"].any()
    lost = compare_to_plan(_executions(cands, drop_link=True), cands)
    assert not lost["same_links"].any() and lost["max_offset_mm"].isna().all()
    # why: one planned link does not touch, nothing unplanned does, the other contacts are where planned
    assert (lost["missing_links"] == 1).all() and (lost["extra_links"] == 0).all()
    assert (lost["contacts_compared"] == lost["contacts_within_tol"]).all()
    assert lost["contacts_compared"].tolist() == [2, 2, 1, 1]  # 3 and 2 planned contacts, one link lost
    far = compare_to_plan(_executions(cands, shift=np.array([0.006, 0.0, 0.0])), cands)
    assert far["contacts_compared"].tolist() == [3, 3, 2, 2] and (far["contacts_within_tol"] == 0).all()


def test_an_unplanned_link_touching_is_counted_apart():
    cands = _candidates()
    ex = _executions(cands)
    ex["realised_links"] = [links + ["palm"] for links in ex["realised_links"]]
    ex["realised_points"] = [pts + [0.0, 0.0, 0.0] for pts in ex["realised_points"]]
    cmp = compare_to_plan(ex, cands)
    assert not cmp["same_links"].any() and (cmp["extra_links"] == 1).all() and (cmp["missing_links"] == 0).all()
    assert cmp["contacts_within_tol"].tolist() == [3, 3, 2, 2]  # the planned ones are still where planned


def test_realised_candidates_take_only_nominal_executions_with_their_posture():
    cands = _candidates()
    ex = _executions(cands)
    ex.loc[ex["grasp_id"] == "h:o:00001", "outcome"] = "excluded"
    real = realised_candidates(ex, cands)
    assert real["grasp_id"].tolist() == ["h:o:00000"] and real["trial"].tolist() == [0]
    assert real["n_contacts"].tolist() == [3]


class _Hand(SimpleNamespace):
    """Enough of a HandModel for the metrics: two joints, no Jacobian links."""


def test_realised_metrics_equal_the_planned_ones_when_the_physics_followed_the_plan(monkeypatch):
    from graspqm import metrics as M

    cands = _candidates()
    props = SimpleNamespace(com=np.zeros(3), rho=0.05)
    hand = _Hand(limits=np.array([[0.0, 1.0], [0.0, 1.0]]), C=np.eye(2))
    monkeypatch.setattr(M, "contact_jacobians", lambda hand, c, points, links: np.zeros((*points.shape[:2], 3, 2)))
    planned = M.candidate_metrics(cands, props, hand)
    real = realised_metrics(_executions(cands), cands, props, hand)
    assert len(real) == 2
    both = real.merge(planned, on="grasp_id", suffixes=("", "_plan"))
    for m in SEVEN:
        np.testing.assert_allclose(both[m], both[f"{m}_plan"], rtol=1e-9, atol=1e-12)
    assert both["follows_plan"].all()


def test_plan_vs_execution_and_auc_per_hand():
    real = pd.DataFrame({
        "hand": ["h"] * 4, "grasp_id": ["g0", "g1", "g2", "g3"], "contacts_at_lift": [3, 0, 2, 3],
        "same_links": [True, False, True, True], "follows_plan": [True, False, False, True],
        "missing_links": [0, 3, 0, 0], "extra_links": [0, 0, 0, 1], "contacts_compared": [3, 0, 2, 3],
        "contacts_within_tol": [3, 0, 1, 3],
        "closing_shift_mm": [1.0, 9.0, 3.0, 2.0], "outcome": ["stable", "unstable", "unstable", "stable"],
        **{m: [0.9, 0.1, 0.2, 0.8] for m in SEVEN}})
    planned = pd.DataFrame({"grasp_id": ["g0", "g1", "g2", "g3"], "force_closure": [True, True, False, True],
                            **{m: [0.1, 0.9, 0.8, 0.2] for m in SEVEN}})
    t = plan_vs_execution(real, planned).iloc[0]
    assert t["family"] == "all"
    assert t["nominal executions"] == 4
    assert t["no contact at lift"] == pytest.approx(0.25)
    assert t["no contact at lift (force-closure plans)"] == pytest.approx(1 / 3)
    assert t["follow the plan (5 mm)"] == pytest.approx(0.5)
    assert t["a planned link not touching"] == pytest.approx(0.25)
    assert t["an unplanned link touching"] == pytest.approx(0.25)
    assert t["planned contacts within 5 mm"] == pytest.approx(7 / 8)
    assert t["closing shift median (mm)"] == pytest.approx(2.5)
    assert t["same links, a contact over 5 mm"] == pytest.approx(0.25)  # g2: its links, one contact 5 mm off
    # per family: the hand's row, then one per family, each over its own executions
    fam = plan_vs_execution(real.assign(family=["power", "precision", "precision", "power"]), planned)
    assert fam["family"].tolist() == ["all", "power", "precision"]
    assert fam["nominal executions"].tolist() == [4, 2, 2]
    assert fam["follow the plan (5 mm)"].tolist() == pytest.approx([0.5, 1.0, 0.0])
    assert fam["no contact at lift"].tolist() == pytest.approx([0.25, 0.0, 0.5])
    auc = metric_success_auc(real, planned)
    assert (auc["auc_realised"] == 1.0).all() and (auc["auc_planned"] == 0.0).all()


def test_missing_realised_columns_are_named():
    cands = _candidates()
    with pytest.raises(InputError, match="realised_points"):
        compare_to_plan(_executions(cands).drop(columns=["realised_points"]), cands)


def test_preshape_labels_count_each_cluster_once_per_value():
    from graspqm.realised import preshape_labels

    ds = pd.DataFrame({"grasp_id": ["a", "a", "b", "c"], "hand": "h",
                       "category": ["robust", "robust", "futile", "futile"]})
    cands = pd.DataFrame({"grasp_id": ["a", "b", "c"], "pre_aperture": [0.0, 0.3, 0.3],
                          "pre_spread": np.radians([0.0, 60.0, 60.0])})
    t = preshape_labels(ds, cands).set_index(["preshape", "value"])
    assert t.loc[("pre_aperture", 0.3), "clusters"] == 2 and t.loc[("pre_aperture", 0.3), "futile"] == 1.0
    assert t.loc[("pre_spread", 0.0), "robust"] == 1.0
    # Wilson's 95 % interval, by hand: z = 1.96, k = n = 2 -> n / (n + z^2) = 2 / 5.8416
    assert t.loc[("pre_aperture", 0.3), "futile_low95"] == pytest.approx(2 / (2 + 1.959964 ** 2), rel=1e-5)
    assert t.loc[("pre_aperture", 0.0), "futile_low95"] == 0.0  # no Futile cluster


def test_the_family_table_counts_palm_side_and_palm_link_contacts_per_hand():
    """h's palm side is its palm and a knuckle; g's palm link is called base."""
    pts = np.array([[0.05, 0, 0], [-0.05, 0, 0]]).ravel().tolist()
    nrm = np.array([[-1.0, 0, 0], [1.0, 0, 0]]).ravel().tolist()
    links = [["palm", "f1"], ["knuckle", "f1"], ["f1", "f2"], ["base", "f1"]]
    cands = pd.DataFrame({"grasp_id": [f"{h}:o:{k}" for h, k in zip("hhhg", range(4))], "hand": list("hhhg"),
                          "family": ["power", "power", "precision", "power"], "contact_links": links,
                          "contact_points": [pts] * 4, "contact_normals": [nrm] * 4, "n_contacts": [2] * 4})
    ds = pd.DataFrame({"grasp_id": cands["grasp_id"].repeat(2).to_numpy(), "hand": cands["hand"].repeat(2).to_numpy(),
                       "weight_variant": "w", "binary": ["stable", "unstable"] * 4, "category": ["fragile"] * 8})
    t = family_table(cands, ds, None, {"h": ("palm", ("palm", "knuckle")), "g": ("base", ("base",))})
    t = t.set_index(["hand", "family"])
    assert t.loc[("h", "power"), "palm_contact"] == 1.0 and t.loc[("h", "power"), "palm_link_contact"] == 0.5
    assert t.loc[("h", "precision"), "palm_contact"] == 0.0
    assert t.loc[("g", "power"), "palm_contact"] == 1.0 and t.loc[("g", "power"), "palm_link_contact"] == 1.0
    assert (t["within_30deg_of_antipodal"] == 1.0).all() and (t["success_rate"] == 0.5).all()
    assert (t["fragile_share"] == 1.0).all()


def test_the_family_table_splits_success_by_the_planned_contacts_antipodality():
    pts = np.array([[0.05, 0, 0], [-0.05, 0, 0]]).ravel().tolist()
    flush = np.array([[-1.0, 0, 0], [1.0, 0, 0]]).ravel().tolist()  # inward, along the line: 0 deg
    c60, s60 = np.cos(np.radians(60.0)), np.sin(np.radians(60.0))
    leaning = np.array([[-c60, s60, 0], [1.0, 0, 0]]).ravel().tolist()  # one normal 60 deg off the line
    cands = pd.DataFrame({"grasp_id": ["h:o:0", "h:o:1", "h:o:2"], "hand": "h", "family": "antipodal",
                          "contact_links": [["f1", "f2"]] * 3, "contact_points": [pts] * 3,
                          "contact_normals": [flush, flush, leaning], "n_contacts": [2] * 3})
    ds = pd.DataFrame({"grasp_id": ["h:o:0"] * 2 + ["h:o:1"] * 2 + ["h:o:2"] * 3, "hand": "h",
                       "weight_variant": "w", "category": "fragile",
                       "binary": ["stable", "stable", "stable", "unstable", "unstable", "unstable", "stable"]})
    t = family_table(cands, ds).set_index(["hand", "family"]).loc[("h", "antipodal")]
    assert t["within_30deg_of_antipodal"] == pytest.approx(2 / 3)
    assert t["success_rate"] == pytest.approx(4 / 7)
    assert t["success_within_30deg"] == pytest.approx(3 / 4) and t["success_beyond_30deg"] == pytest.approx(1 / 3)


def test_a_realised_contact_inside_the_planned_patch_follows_it_and_one_beyond_its_edge_does_not():
    # The jaw's pads (x 20-30 mm, y +-10 mm, z 0-54 mm at an opening of 20 mm a side) lie flat on
    # a box's faces x = +-20 mm: each pad's planned patch is the 20 x 49 mm of face under it.
    import trimesh

    from graspqm.hands import load_hand
    from graspqm.realised import PATCH_COLUMNS, planned_patches

    hand = load_hand(Path(__file__).resolve().parents[2] / "config/hands/parallel_jaw/hand.yaml")
    box = trimesh.creation.box(extents=(0.04, 0.10, 0.085))
    box.apply_translation((0.0, 0.0, 0.0475))
    planned = [[0.02, 0.0, 0.03], [-0.02, 0.0, 0.03]]
    cands = pd.DataFrame([dict(grasp_id="j:box:0", px=0.0, py=0.0, pz=0.0, qx=0.0, qy=0.0, qz=0.0, qw=1.0,
                               q_final=[0.02, 0.02], contact_links=["pj_finger_right", "pj_finger_left"],
                               contact_points=planned)])
    patches = planned_patches(cands, box, hand)
    right = patches["j:box:0"][0]
    assert right[0] == pytest.approx(planned[0])  # the planned point first
    assert np.abs(right[:, 0] - 0.02).max() < 1e-9  # all on the face the pad lies on
    assert right[:, 1].min() > -0.0115 and right[:, 1].max() < 0.0115  # under the pad (1 mm of tolerance)
    assert right[:, 2].min() > 0.0045 and right[:, 2].max() < 0.0555
    assert len(right) > 50  # sampled every ~2 mm: the 20 x 49 mm face holds ~250 samples
    inside, beyond = [0.02, 0.009, 0.05], [0.02, 0.025, 0.03]  # 21.9 mm from the planned point; 15 mm beyond the pad
    execs = pd.DataFrame({"grasp_id": ["j:box:0"] * 2, "trial": [0, 1], "nominal": True, "outcome": "stable",
                          "realised_links": [["pj_finger_right", "pj_finger_left"]] * 2,
                          "realised_points": [[inside, planned[1]], [beyond, planned[1]]]})
    r = compare_to_plan(execs, cands, patches=patches)
    assert set(PATCH_COLUMNS) <= set(r.columns)
    assert r["follows_plan"].tolist() == [False, False]  # both right contacts over 5 mm from the point
    assert r["follows_plan_patch"].tolist() == [True, False]
    assert r["max_patch_offset_mm"].iloc[0] < 2.5  # the nearest sample of a ~2 mm grid
    assert r["max_patch_offset_mm"].iloc[1] == pytest.approx(15.0, abs=1.5)  # to the edge samples (y <= 11 mm)
    assert r["contacts_within_tol_patch"].tolist() == [2, 1]
