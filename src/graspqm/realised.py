"""The realised grasp: what touched the object when the lift started, beside the plan.

The metrics describe the planned grasp (the kinematic closing onto a fixed object);
the label comes from the physics, where the object can move while the hand closes.
Each execution records the hand links touching the object at the start of the lift,
their contact points and inward normals in the object frame (``realised_links``,
``realised_points``, ``realised_normals``) and how far the object moved while the
hand closed (``closing_shift_mm``). This module compares that with the plan
(:func:`compare_to_plan`) and turns the realised contacts of the nominal executions
into a candidates-shaped table (:func:`realised_candidates`), so the seven metrics of
the realised grasp come from the very code of the planned ones
(:func:`graspqm.metrics.candidate_metrics`). ``docs/simulation.md`` ("Plan and
execution") gives the figures of the default study.
"""

from __future__ import annotations


import numpy as np
import pandas as pd
import trimesh
from scipy.spatial import ConvexHull, cKDTree
from scipy.spatial.transform import Rotation
from scipy.stats import binomtest
from sklearn.metrics import roc_auc_score

from .errors import InputError
from .kinematics import fk
from .metrics import SEVEN, candidate_metrics

#: Realised contacts this close (m) to the planned ones, on the same links, follow the plan.
MATCH_TOL = 0.005

#: The planned contact *patch* of a link: the object's surface points within this distance (m)
#: of the link at the planned posture (the planner's ``contact_tol``, docs/candidates.md
#: "Contacts"), sampled about every :data:`PATCH_SPACING` m. A flat link on a flat face touches
#: a patch, of which the planner records one point; the physics records the force-weighted
#: middle of what touches, which can lie far from that point and inside the patch.
PATCH_TOL = 0.001
PATCH_SPACING = 0.002

_PLAN = ("grasp_id", "contact_links", "contact_points")
_REALISED = ("grasp_id", "trial", "nominal", "outcome", "realised_links", "realised_points")


def _require(df: pd.DataFrame, cols, what: str) -> None:
    missing = [c for c in cols if c not in df.columns]
    if missing:
        raise InputError(what, f"missing column(s) {missing}", key="columns")


def planned_patches(candidates: pd.DataFrame, mesh: trimesh.Trimesh, hand, tol: float = PATCH_TOL,
                    spacing: float = PATCH_SPACING, reach: float = 0.05) -> dict:
    """Each planned contact's patch: the object's surface points within ``tol`` of its link.

    The object's surface is sampled about every ``spacing`` m (``trimesh.sample.sample_surface``,
    seed 0); for each planned contact, the samples within ``reach`` of the planned point are
    taken into the link's frame at the planned palm pose and joint values (``q_final``) and kept
    where they lie within ``tol`` of every face plane of the convex hull of the link's collision
    mesh (``HandModel.link_meshes``; ``scipy.spatial.ConvexHull`` equations): inside the hull or
    within ``tol`` of it (up to ``tol`` x sqrt(3) beyond a corner). The planned point is always
    in its patch.

    Returns
    -------
    dict
        ``grasp_id`` -> list, per planned contact (``contact_links`` order), of (k, 3) points
        in the object frame.
    """
    _require(candidates, (*_PLAN, "q_final", "px", "py", "pz", "qx", "qy", "qz", "qw"), "candidates")
    out: dict = {}
    if len(candidates) == 0:
        return out
    count = max(1000, int(np.ceil(float(mesh.area) / spacing ** 2)))
    samples = np.asarray(trimesh.sample.sample_surface(mesh, count, seed=0)[0], dtype=float)
    tree = cKDTree(samples)
    q = np.array([np.asarray(x, dtype=float) for x in candidates["q_final"]])
    frames = fk(hand, q)
    R_op = Rotation.from_quat(candidates[["qx", "qy", "qz", "qw"]].to_numpy(float)).as_matrix()  # palm -> object
    t_op = candidates[["px", "py", "pz"]].to_numpy(float)
    planes: dict = {}
    for i, (gid, links, pts) in enumerate(candidates[list(_PLAN)].itertuples(index=False)):
        pts = np.asarray(pts, dtype=float).reshape(-1, 3)
        patches = []
        for ln, p in zip(links, pts):
            if ln not in planes:
                lm = hand.link_meshes(ln) if ln in frames else None
                planes[ln] = ConvexHull(np.asarray(lm.vertices, dtype=float)).equations if lm is not None else None
            eq = planes[ln]
            near = samples[tree.query_ball_point(p, reach)] if eq is not None else np.zeros((0, 3))
            if len(near):
                F = frames[ln][i]  # link -> palm
                R = R_op[i] @ F[:3, :3]  # link -> object
                x = R_op[i] @ F[:3, 3] + t_op[i]
                in_link = (near - x) @ R  # object -> link frame
                near = near[(in_link @ eq[:, :3].T + eq[:, 3]).max(axis=1) <= tol]
            patches.append(np.vstack([p[None], near]))
        out[gid] = patches
    return out


def compare_to_plan(executions: pd.DataFrame, candidates: pd.DataFrame, tol: float = MATCH_TOL,
                    patches: dict | None = None) -> pd.DataFrame:
    """Per execution: do the realised contacts follow the plan?

    Parameters
    ----------
    executions : DataFrame
        Executions with the realised columns (rows that ran no physics have no contacts).
    candidates : DataFrame
        Their candidates (``contact_links``, ``contact_points``).
    tol : float
        m.
    patches : dict, optional
        :func:`planned_patches` of the candidates: adds the same comparison against each
        planned contact's patch instead of its point.

    Returns
    -------
    DataFrame
        ``grasp_id``, ``trial``, ``same_links`` (the realised links are the planned
        ones), ``max_offset_mm`` (largest distance between a planned contact and the
        realised contact of the same link; NaN where a planned link does not touch),
        ``follows_plan`` (same links, every offset within ``tol``), and what makes a grasp
        not follow it: ``missing_links`` (planned links not touching), ``extra_links``
        (touching links the plan did not have), ``contacts_compared`` (planned contacts
        whose link touches) and ``contacts_within_tol`` (of those, within ``tol``). With
        ``patches``, also ``max_patch_offset_mm``, ``follows_plan_patch`` and
        ``contacts_within_tol_patch``: the same with each offset measured from the realised
        point to the nearest point of the planned patch.
    """
    _require(executions, _REALISED, "executions")
    _require(candidates, _PLAN, "candidates")
    plan = {gid: (list(links), np.asarray(pts, dtype=float).reshape(-1, 3))
            for gid, links, pts in candidates[list(_PLAN)].itertuples(index=False)}
    rows = []
    for gid, trial, links, pts in executions[["grasp_id", "trial", "realised_links", "realised_points"]].itertuples(
            index=False):
        p_links, p_pts = plan.get(gid, ([], np.zeros((0, 3))))
        r_links = list(links)
        r_pts = np.asarray(pts, dtype=float).reshape(-1, 3)
        same = sorted(r_links) == sorted(p_links) and len(p_links) > 0
        offsets = []
        for ln, pp in zip(p_links, p_pts):
            if ln in r_links:
                offsets.append(float(np.linalg.norm(r_pts[r_links.index(ln)] - pp)))
            else:
                offsets.append(np.nan)
        worst = float(np.max(offsets)) if offsets and not np.isnan(offsets).any() else np.nan
        compared = [d for d in offsets if not np.isnan(d)]
        row = (gid, int(trial), same, 1000.0 * worst, bool(same and worst <= tol),
               len(set(p_links) - set(r_links)), len(set(r_links) - set(p_links)), len(compared),
               sum(d <= tol for d in compared))
        if patches is not None:
            pa = patches.get(gid, [])
            po = [float(np.min(np.linalg.norm(patch - r_pts[r_links.index(ln)], axis=1))) if ln in r_links else np.nan
                  for ln, patch in zip(p_links, pa)]
            pw = float(np.max(po)) if po and not np.isnan(po).any() else np.nan
            row += (1000.0 * pw, bool(same and pw <= tol), sum(d <= tol for d in po if not np.isnan(d)))
        rows.append(row)
    cols = ["grasp_id", "trial", *COMPARE_COLUMNS] + (list(PATCH_COLUMNS) if patches is not None else [])
    return pd.DataFrame(rows, columns=cols)


#: What :func:`compare_to_plan` adds per execution.
COMPARE_COLUMNS = ("same_links", "max_offset_mm", "follows_plan", "missing_links", "extra_links",
                   "contacts_compared", "contacts_within_tol")
#: And with the planned patches.
PATCH_COLUMNS = ("max_patch_offset_mm", "follows_plan_patch", "contacts_within_tol_patch")


def realised_candidates(executions: pd.DataFrame, candidates: pd.DataFrame) -> pd.DataFrame:
    """The nominal executions' realised grasps as a candidates table, one row per execution.

    The palm pose and the final joint values are the candidate's (the hand holds the
    planned posture up to the touch tolerance; the object's shift is in the contacts,
    which are in the object frame). Executions that ran no physics, or were excluded,
    are left out: they have no realised grasp.

    Returns
    -------
    DataFrame
        The candidate's columns with ``contact_points``, ``contact_normals``,
        ``contact_links`` and ``n_contacts`` replaced by the realised ones, plus ``trial``,
        ``stable_pose``, ``weight_variant`` and ``outcome``.
    """
    _require(executions, (*_REALISED, "realised_normals", "stable_pose", "weight_variant"), "executions")
    nominal = executions[executions["nominal"].astype(bool) & (executions["outcome"] != "excluded")]
    keep = ["grasp_id", "trial", "stable_pose", "weight_variant", "outcome", "realised_links", "realised_points",
            "realised_normals"]
    base = candidates.drop(columns=[c for c in ("contact_points", "contact_normals", "contact_links", "n_contacts")
                                    if c in candidates.columns])
    out = nominal[keep].merge(base, on="grasp_id", how="inner", validate="many_to_one")
    out["contact_links"] = [list(x) for x in out.pop("realised_links")]
    out["contact_points"] = [np.asarray(x, dtype=float).tolist() for x in out.pop("realised_points")]
    out["contact_normals"] = [np.asarray(x, dtype=float).tolist() for x in out.pop("realised_normals")]
    out["n_contacts"] = [len(x) for x in out["contact_links"]]
    # the posture the hand held at the lift: Q_D1 and Q_D2 of the realised grasp
    realised_q = nominal.set_index(["grasp_id", "trial"])["realised_q"]
    out["q_final"] = [list(realised_q.loc[(g, t)]) for g, t in zip(out["grasp_id"], out["trial"])]
    return out.reset_index(drop=True)


#: Columns of ``metrics_realised.parquet`` besides the metrics.
REALISED_COLUMNS = ("grasp_id", "trial", "stable_pose", "weight_variant", "outcome", "closing_shift_mm",
                    "contacts_at_lift", *COMPARE_COLUMNS)


def realised_metrics(executions: pd.DataFrame, candidates: pd.DataFrame, properties, hand, mesh=None,
                     **metric_params) -> pd.DataFrame:
    """The seven metrics (and extras) of every nominal execution's realised grasp.

    One row per nominal, non-excluded execution: :data:`REALISED_COLUMNS` (and, with the
    object's ``mesh``, :data:`PATCH_COLUMNS`: the comparison with the planned patches,
    :func:`planned_patches`), then the columns of :func:`graspqm.metrics.candidate_metrics`
    computed on the realised contacts and posture (:func:`realised_candidates`).
    """
    real = realised_candidates(executions, candidates)
    if len(real) == 0:
        m = candidate_metrics(real, properties, hand, **metric_params)
        names = REALISED_COLUMNS + (PATCH_COLUMNS if mesh is not None else ())
        cols = {c: pd.Series(dtype=object if c in ("grasp_id", "weight_variant", "outcome") else float)
                for c in names}
        return pd.concat([pd.DataFrame(cols), m.drop(columns=["grasp_id"])], axis=1)
    m = candidate_metrics(real, properties, hand, **metric_params)
    patches = None
    if mesh is not None:
        patches = planned_patches(candidates[candidates["grasp_id"].isin(set(real["grasp_id"]))], mesh, hand)
    cmp = compare_to_plan(executions.merge(real[["grasp_id", "trial"]], on=["grasp_id", "trial"]), candidates,
                          patches=patches)
    ex = executions.set_index(["grasp_id", "trial"])
    out = real[["grasp_id", "trial", "stable_pose", "weight_variant", "outcome"]].copy()
    key = list(zip(out["grasp_id"], out["trial"]))
    out["closing_shift_mm"] = ex.loc[key, "closing_shift_mm"].to_numpy(float)
    out["contacts_at_lift"] = ex.loc[key, "contacts_at_lift"].to_numpy(int)
    out = out.merge(cmp, on=["grasp_id", "trial"], how="left", validate="one_to_one")
    metrics = m.drop(columns=["grasp_id"]).reset_index(drop=True)
    metrics.attrs = {}
    return pd.concat([out.reset_index(drop=True), metrics], axis=1)


def plan_vs_execution(realised: pd.DataFrame, planned_metrics: pd.DataFrame) -> pd.DataFrame:
    """Per hand, and per hand and grasp family: how far the physics followed the plan over the
    nominal executions.

    Parameters
    ----------
    realised : DataFrame
        ``metrics_realised`` rows of every pair, with a ``hand`` column (and ``family``, for
        the rows per family).
    planned_metrics : DataFrame
        The planned ``metrics`` rows (``grasp_id``, ``force_closure``) of the same pairs.

    Returns
    -------
    DataFrame
        One row per hand (``family`` "all"), then one per hand and family: nominal
        executions, the share with no hand link touching at the lift (all, and among plans in
        force closure), the share whose realised contacts follow the plan (same links, within
        :data:`MATCH_TOL`), why the others do not (a planned link not touching; an unplanned
        link touching; the planned links alone, a contact farther than :data:`MATCH_TOL`; the
        share of planned contacts on touching links within :data:`MATCH_TOL`; the last two also
        of the planned patch where ``realised`` has :data:`PATCH_COLUMNS`), the median and 90th
        percentile of ``closing_shift_mm``, and the stable share.
    """
    fc = planned_metrics.set_index("grasp_id")["force_closure"]

    def row(hand, family, g):
        plan_fc = g["grasp_id"].map(fc).fillna(False).astype(bool)
        return {
            "hand": hand,
            "family": family,
            "nominal executions": len(g),
            "no contact at lift": float((g["contacts_at_lift"] == 0).mean()),
            "no contact at lift (force-closure plans)": float((g.loc[plan_fc, "contacts_at_lift"] == 0).mean())
            if plan_fc.any() else float("nan"),
            "same links": float(g["same_links"].mean()),
            "follow the plan (5 mm)": float(g["follows_plan"].mean()),
            "a planned link not touching": float((g["missing_links"] > 0).mean()),
            "an unplanned link touching": float((g["extra_links"] > 0).mean()),
            "same links, a contact over 5 mm": float((g["same_links"] & ~g["follows_plan"].astype(bool)).mean()),
            "planned contacts within 5 mm": float(g["contacts_within_tol"].sum() / g["contacts_compared"].sum())
            if g["contacts_compared"].sum() else float("nan"),
            **({"follow the plan (5 mm of the patch)": float(g["follows_plan_patch"].mean()),
                "planned contacts within 5 mm of the patch":
                    float(g["contacts_within_tol_patch"].sum() / g["contacts_compared"].sum())
                    if g["contacts_compared"].sum() else float("nan")}
               if "follows_plan_patch" in g.columns else {}),
            "closing shift median (mm)": float(g["closing_shift_mm"].median()),
            "closing shift p90 (mm)": float(g["closing_shift_mm"].quantile(0.9)),
            "stable": float((g["outcome"] == "stable").mean()),
        }

    rows = []
    for hand, g in realised.groupby("hand", sort=True):
        rows.append(row(hand, "all", g))
        if "family" in g.columns:
            rows += [row(hand, fam, gf) for fam, gf in g.groupby("family", sort=True)]
    return pd.DataFrame(rows)


def metric_success_auc(realised: pd.DataFrame, planned_metrics: pd.DataFrame) -> pd.DataFrame:
    """How well each metric alone ranks stable above unstable nominal executions, planned vs realised.

    The ROC AUC of each of the seven metrics against the execution's outcome (0.5: no
    better than chance; below 0.5: higher values go with failure), per hand, once with
    the planned grasp's value and once with the realised grasp's value of the very same
    executions.

    Returns
    -------
    DataFrame
        ``hand``, ``metric``, ``executions``, ``auc_planned``, ``auc_realised``.
    """
    planned = planned_metrics.set_index("grasp_id")
    rows = []
    for hand, g in realised.groupby("hand", sort=True):
        y = (g["outcome"] == "stable").to_numpy()
        for metric in SEVEN:
            pv = g["grasp_id"].map(planned[metric]).to_numpy(float)
            rv = g[metric].to_numpy(float)
            ok = np.isfinite(pv) & np.isfinite(rv)
            two = ok.any() and 0 < y[ok].sum() < ok.sum()
            rows.append({"hand": hand, "metric": metric, "executions": int(ok.sum()),
                         "auc_planned": float(roc_auc_score(y[ok], pv[ok])) if two else float("nan"),
                         "auc_realised": float(roc_auc_score(y[ok], rv[ok])) if two else float("nan")})
    return pd.DataFrame(rows)


def preshape_labels(datasets: pd.DataFrame, candidates: pd.DataFrame) -> pd.DataFrame:
    """Category shares of the labelled clusters per preshape value, per hand.

    A preshape value whose clusters are nearly all Futile says the physics cannot carry
    out grasps planned from it (or that they are bad grasps): this table shows which.

    Returns
    -------
    DataFrame
        ``hand``, ``preshape`` (a ``pre_*`` column of the candidates), ``value``
        (degrees for angles), ``clusters``, ``robust``, ``fragile``, ``futile`` (shares), and
        ``futile_low95``, the Wilson 95 % lower bound of the Futile share
        (``scipy.stats.binomtest``): a value with one cluster, all Futile, reads 1.0 but
        bounds it only at 0.21, so only a high lower bound says the value itself fails.
    """
    _require(datasets, ("grasp_id", "hand", "category"), "datasets")
    clusters = datasets.drop_duplicates("grasp_id")[["grasp_id", "hand", "category"]]
    pre = [c for c in candidates.columns if c.startswith("pre_")]
    merged = clusters.merge(candidates[["grasp_id", *pre]], on="grasp_id", how="inner", validate="one_to_one")
    rows = []
    for hand, g in merged.groupby("hand", sort=True):
        for col in pre:
            if g[col].isna().all():
                continue
            values = g[col].to_numpy(float)
            shown = np.round(np.degrees(values), 1) if col != "pre_aperture" else np.round(values, 3)
            for v in np.unique(shown[np.isfinite(shown)]):
                sel = g[shown == v]
                share = sel["category"].value_counts(normalize=True)
                futile = int((sel["category"] == "futile").sum())
                low = binomtest(futile, len(sel)).proportion_ci(0.95, method="wilson").low
                rows.append({"hand": hand, "preshape": col, "value": float(v), "clusters": len(sel),
                             **{k: float(share.get(k, 0.0)) for k in ("robust", "fragile", "futile")},
                             "futile_low95": float(low)})
    return pd.DataFrame(rows, columns=["hand", "preshape", "value", "clusters", "robust", "fragile", "futile",
                                       "futile_low95"])


def antipodal_angle(points, normals, n: int) -> float:
    """Degrees by which the best-opposed pair of a grasp's contacts misses antipodal: the smallest, over
    pairs, of the larger angle between the pair's connecting line and each inward normal (0: exactly
    antipodal; nan with fewer than two contacts)."""
    if n < 2:
        return float("nan")
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    N = np.asarray(normals, dtype=float).reshape(-1, 3)
    best = np.inf
    for i in range(n):
        for j in range(i + 1, n):
            u = P[j] - P[i]
            d = np.linalg.norm(u)
            if d < 1e-9:
                continue
            u /= d
            a = max(np.degrees(np.arccos(np.clip(N[i] @ u, -1, 1))), np.degrees(np.arccos(np.clip(-N[j] @ u, -1, 1))))
            best = min(best, a)
    return float(best) if np.isfinite(best) else float("nan")


def within_antipodal(candidates: pd.DataFrame, deg: float = 30.0) -> np.ndarray:
    """Per candidate: is its best-opposed contact pair within ``deg`` of antipodal (:func:`antipodal_angle`)?"""
    return np.array([antipodal_angle(p, nr, k) <= deg for p, nr, k in
                     zip(candidates["contact_points"], candidates["contact_normals"], candidates["n_contacts"])],
                    dtype=bool)


def family_table(candidates: pd.DataFrame, datasets: pd.DataFrame, summaries: pd.DataFrame | None = None,
                 palms: dict | None = None) -> pd.DataFrame:
    """Per hand and grasp family: candidates, acceptance of the family's attempts, palm contact, contacts
    within 30 degrees of antipodal, voting executions, success rate (stable over voting; also apart for
    the candidates within and beyond 30 degrees of antipodal) and the shares of Robust / Fragile / Futile
    clusters (docs/candidates.md, "Grasp families"); with the summaries,
    each family's acceptance and the objects it was retired on.

    ``palms``: hand -> ``(palm_link, palm_side_links)`` (the hand summary's ``palm_link`` and
    ``palm_side_links``); ``palm_contact`` counts a contact on any palm-side link (what makes a power
    grasp), ``palm_link_contact`` one on the palm link itself. Without it, the link named ``palm``.
    """
    c = candidates.assign(family=candidates["family"] if "family" in candidates else "precision")
    palms = palms or {}
    link = [palms.get(h, ("palm", ("palm",)))[0] for h in c["hand"]]
    side = [set(palms.get(h, ("palm", ("palm",)))[1]) for h in c["hand"]]
    c = c.assign(palm_side=[bool(s.intersection(links)) for s, links in zip(side, c["contact_links"])],
                 palm=[ln in list(links) for ln, links in zip(link, c["contact_links"])],
                 antipodal30=within_antipodal(c))
    out = c.groupby(["hand", "family"]).agg(candidates=("grasp_id", "size"), palm_contact=("palm_side", "mean"),
                                             palm_link_contact=("palm", "mean"),
                                             within_30deg_of_antipodal=("antipodal30", "mean"))
    if summaries is not None and len(summaries) and "family" in summaries:
        s = summaries[summaries["family"] != "all"].groupby(["hand", "family", "reason"])["count"].sum().unstack()
        out = out.join((s["accepted"] / s["attempts"]).rename("acceptance"))
        if "retired" in s:  # on how many objects the family found nothing and was no longer drawn
            out = out.join(s["retired"].fillna(0).astype(int).rename("retired_on_objects"))
    ds = datasets.assign(family=datasets["grasp_id"].map(c.set_index("grasp_id")["family"]))
    votes = ds[ds["binary"].isin(["stable", "unstable"])]
    out = out.join(votes.groupby(["hand", "family"]).agg(voting_executions=("binary", "size"),
                                                         success_rate=("binary", lambda b: (b == "stable").mean())))
    # does the planned contacts' antipodality tell success apart within a family?
    near = votes["grasp_id"].map(c.set_index("grasp_id")["antipodal30"]).astype(bool)
    stable = votes["binary"] == "stable"
    for name, sel in (("success_within_30deg", near), ("success_beyond_30deg", ~near)):
        out = out.join(stable[sel].groupby([votes["hand"][sel], votes["family"][sel]]).mean().rename(name))
    clusters = ds.drop_duplicates(["grasp_id", "weight_variant"])
    shares = clusters.groupby(["hand", "family"])["category"].value_counts(normalize=True).unstack(fill_value=0.0)
    out = out.join(shares.reindex(columns=["robust", "fragile", "futile"], fill_value=0.0).add_suffix("_share"))
    return out.reset_index()
