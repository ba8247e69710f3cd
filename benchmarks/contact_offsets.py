"""Where the realised contacts stray from the planned ones: along the normal or across it, and why.

``plan_vs_execution`` counts a nominal execution as following its plan when every planned
contact on a touching link lies within 5 mm of that link's realised contact. This splits each
planned-vs-realised offset (the force-weighted centroid the physics records at the lift,
``realised_points``, against the planned contact of the same link) into its component along
the planned normal and the one across it (tangential), per hand x object of a finished
study, beside the object's physics shape (``properties.json``: method, parts, vertices per
part), and the same split by how far the contact's finger turned from its planned angle.

``--rerun`` runs the nominal executions (one per feasible stable pose, no pose noise,
untilted, the first weight variant) of the first ``--candidates`` candidates of the given
pairs again, each with the object's convex parts made at every ``--part-caps`` value
(``object_prep.convex.max_part_vertices``; the study's other decomposition settings, coacd's
cache shared), and reports the same split and the cost of a step for each: does the physics
shape move the contacts?

Usage::

    .venv/bin/python benchmarks/contact_offsets.py RESULTS --commit C [--out FILE.md]
    .venv/bin/python benchmarks/contact_offsets.py RESULTS --commit C --rerun barrett:bottle_050 \
        --candidates 40 --part-caps 64 0 [--out FILE.md]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from graspqm.convex import convex_decomposition, convex_parts_text  # noqa: E402
from graspqm.hands import load_hand  # noqa: E402
from graspqm.objects import ObjectModel, load_object  # noqa: E402
from graspqm.realised import MATCH_TOL, compare_to_plan  # noqa: E402
from graspqm.simulation import run_shard  # noqa: E402
from graspqm.tables import markdown_table  # noqa: E402

#: The nominal draw alone (as contact_patch.py and bench_plan_vs_execution.py).
NOMINAL_ONLY = {"pose_noise": {"samples": 1}, "nominal_first": True, "min_votes": 1, "max_draws": 0,
                "gravity_tilts_deg": [0]}
#: Bins (deg) of how far a contact's finger chain turned from its planned angles at the lift.
TURN_BINS = [0.0, 1.0, 2.0, 3.0, 5.0, 10.0, 360.0]
TURN_LABELS = ["0-1", "1-2", "2-3", "3-5", "5-10", ">=10"]


def contact_offsets(cands: pd.DataFrame, execs: pd.DataFrame, chains: dict[str, list[int]] | None = None) -> pd.DataFrame:
    """One row per planned contact on a link that touches at the lift, over nominal non-excluded executions.

    Columns ``grasp_id, link, offset_mm, normal_mm`` (signed, along the planned normal, which points
    into the object: negative = the realised point lies outside the planned one),
    ``tangential_mm`` and, with ``chains`` (link -> indices of the joints from the finger's root
    to that link), ``turn_deg``: the summed absolute difference of those joints between the
    realised and the planned configuration.
    """
    plan = cands.set_index("grasp_id")
    e = execs[execs["nominal"] & (execs["outcome"] != "excluded")]
    rows = []
    for r in e.itertuples():
        c = plan.loc[r.grasp_id]
        pts = np.reshape(np.asarray(c["contact_points"], dtype=float), (-1, 3))
        nrm = np.reshape(np.asarray(c["contact_normals"], dtype=float), (-1, 3))
        r_links = list(r.realised_links)
        r_pts = np.reshape(np.asarray(r.realised_points, dtype=float), (-1, 3))
        for ln, q, n in zip(c["contact_links"], pts, nrm):
            if ln not in r_links:
                continue
            d = r_pts[r_links.index(ln)] - q
            n = n / np.linalg.norm(n)
            along = float(d @ n)
            row = {"grasp_id": r.grasp_id, "link": ln, "offset_mm": 1e3 * float(np.linalg.norm(d)),
                   "normal_mm": 1e3 * along, "tangential_mm": 1e3 * float(np.linalg.norm(d - along * n))}
            if chains is not None and ln in chains:
                dq = np.asarray(r.realised_q, dtype=float) - np.asarray(c["q_final"], dtype=float)
                row["turn_deg"] = float(np.degrees(np.abs(dq[chains[ln]]).sum()))
            rows.append(row)
    return pd.DataFrame(rows, columns=["grasp_id", "link", "offset_mm", "normal_mm", "tangential_mm", "turn_deg"])


def summarise(d: pd.DataFrame) -> dict:
    """Medians and shares of a :func:`contact_offsets` table."""
    tol = 1e3 * MATCH_TOL
    return {"contacts": len(d),
            "offset_median_mm": round(float(d["offset_mm"].median()), 2),
            "normal_median_mm": round(float(d["normal_mm"].median()), 2),
            "tangential_median_mm": round(float(d["tangential_mm"].median()), 2),
            "tangential_p80_mm": round(float(d["tangential_mm"].quantile(0.8)), 2),
            "within_tol": round(float((d["offset_mm"] <= tol).mean()), 3)}


#: Bullet's collision margin of a convex mesh (m): contact points lie on the shape inflated by it
#: (tests/unit/simulation/test_contact_margin.py).
MARGIN = 0.001


def moved_by_margin(execs: pd.DataFrame, margin: float = MARGIN) -> pd.DataFrame:
    """``execs`` with each realised point moved ``margin`` along its (inward) normal: back onto the
    object's own surface from the inflated one pybullet reports."""
    out = execs.copy()
    moved = []
    for pts, nrm in zip(execs["realised_points"], execs["realised_normals"]):
        P = np.asarray(pts, dtype=float).reshape(-1, 3)
        N = np.asarray(nrm, dtype=float).reshape(-1, 3)
        N = N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-12)
        moved.append((P + margin * N).ravel().tolist())
    out["realised_points"] = moved
    return out


def margin_table(pairs: list[tuple[str, pd.DataFrame, pd.DataFrame]]) -> pd.DataFrame:
    """Per hand: the share of nominal non-excluded executions that follow their plan, and of
    contacts within tolerance, as recorded and with the points moved back by :data:`MARGIN`."""
    per = []
    for hand, cands, execs in pairs:
        e = execs[execs["nominal"] & (execs["outcome"] != "excluded")]
        for moved, ex in ((False, e), (True, moved_by_margin(e))):
            f = compare_to_plan(ex, cands)
            per.append({"hand": hand, "moved": moved, "executions": len(f), "follows": int(f["follows_plan"].sum()),
                        "within": int(f["contacts_within_tol"].sum()), "compared": int(f["contacts_compared"].sum())})
    t = pd.DataFrame(per).groupby(["hand", "moved"], sort=True).sum()
    rows = []
    for hand in t.index.get_level_values("hand").unique():
        raw, moved = t.loc[(hand, False)], t.loc[(hand, True)]
        rows.append({"hand": hand, "executions": int(raw["executions"]),
                     "follows_plan": round(raw["follows"] / max(raw["executions"], 1), 3),
                     "follows_plan_margin_removed": round(moved["follows"] / max(moved["executions"], 1), 3),
                     "contacts_within_tol": round(raw["within"] / max(raw["compared"], 1), 3),
                     "contacts_within_tol_margin_removed": round(moved["within"] / max(moved["compared"], 1), 3)})
    return pd.DataFrame(rows)


def missing_links(cands: pd.DataFrame, execs: pd.DataFrame) -> pd.DataFrame:
    """Per nominal non-excluded execution: its family, whether a planned link does not touch at the
    lift (``missing``: :func:`graspqm.realised.compare_to_plan`'s ``missing_links`` > 0), how many
    links touch, the object's shift and whether it held."""
    e = execs[execs["nominal"] & (execs["outcome"] != "excluded")].reset_index(drop=True)
    cmp = compare_to_plan(e, cands)
    planned = cands.set_index("grasp_id")
    return pd.DataFrame({"family": planned.loc[e["grasp_id"], "family"].to_numpy(),
                         "missing": (cmp["missing_links"] > 0).to_numpy(),
                         "planned_links": [len(planned.at[g, "contact_links"]) for g in e["grasp_id"]],
                         "touching_links": [len(set(x)) for x in e["realised_links"]],
                         "closing_shift_mm": e["closing_shift_mm"].to_numpy(float),
                         "stable": (e["outcome"] == "stable").to_numpy()},
                        columns=["family", "missing", "planned_links", "touching_links", "closing_shift_mm",
                                 "stable"])


def missing_table(per_hand: dict[str, list[pd.DataFrame]]) -> pd.DataFrame:
    """Per hand x family x missing: executions, their share, links planned and touching, shift, held share."""
    rows = []
    for hand, parts in per_hand.items():
        d = pd.concat(parts, ignore_index=True)
        for (fam, miss), g in d.groupby(["family", "missing"], sort=True):
            rows.append({"hand": hand, "family": fam, "a_planned_link_missing": bool(miss), "executions": len(g),
                         "share_of_family": round(len(g) / int((d["family"] == fam).sum()), 3),
                         "planned_links_mean": round(float(g["planned_links"].mean()), 2),
                         "touching_links_mean": round(float(g["touching_links"].mean()), 2),
                         "closing_shift_median_mm": round(float(g["closing_shift_mm"].median()), 2),
                         "stable": round(float(g["stable"].mean()), 3)})
    return pd.DataFrame(rows)


def finger_chains(hand_json: dict) -> dict[str, list[int]]:
    """link -> indices (in the hand's joint order) of the joints from its finger's root down to it."""
    names = [j["name"] for j in hand_json["joints"]]
    own = {j["child"]: names.index(j["name"]) for j in hand_json["joints"]}
    out = {}
    for spec in hand_json["fingers"].values():
        idx = [names.index(j) for j in spec["joints"]]
        for ln in spec["links"]:
            if ln in own and own[ln] in idx:
                out[ln] = idx[:idx.index(own[ln]) + 1]
    return out


def _shape(props: dict) -> dict:
    cv = props.get("convex") or {}
    return {"physics_shape": cv.get("method"), "parts": cv.get("n_parts"),
            "max_vertices_per_part": cv.get("max_vertices_per_part"),
            "hausdorff_mm": round(float(cv["hausdorff_mm"]), 2) if cv.get("hausdorff_mm") is not None else None}


def study_tables(results: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per hand x object offsets of a finished study, and per hand by finger turn."""
    rows, turns, pairs, missing = [], [], [], {}
    for hj in sorted((results / "hands").glob("*/hand.json")):
        h = json.loads(hj.read_text())
        chains = finger_chains(h)
        for cp in sorted((results / h["name"]).glob("*/candidates.parquet")):
            ep = cp.parent / "executions.parquet"
            if not ep.is_file():
                continue
            obj = cp.parent.name
            cands, execs = pd.read_parquet(cp), pd.read_parquet(ep)
            pairs.append((h["name"], cands, execs))
            missing.setdefault(h["name"], []).append(missing_links(cands, execs))
            d = contact_offsets(cands, execs, chains)
            props = json.loads((results / "objects" / obj / "properties.json").read_text())
            rows.append({"hand": h["name"], "object": obj, **summarise(d), **_shape(props)})
            turns.append(d.assign(hand=h["name"]))
    t = pd.concat(turns, ignore_index=True)
    t["finger_turn_deg"] = pd.cut(t["turn_deg"], TURN_BINS, labels=TURN_LABELS, right=False)
    by_turn = pd.DataFrame([{"hand": h, "finger_turn_deg": b, **summarise(g)}
                            for (h, b), g in t.dropna(subset=["turn_deg"]).groupby(["hand", "finger_turn_deg"],
                                                                                     observed=True, sort=True)])
    return pd.DataFrame(rows), by_turn, margin_table(pairs), missing_table(missing)


def rerun_table(results: Path, cfg: dict, pairs: list[str], n: int, caps: list[int]) -> pd.DataFrame:
    """Nominal executions of the first ``n`` candidates of each pair again, with parts made at each cap."""
    rows = []
    convex_cfg = (cfg.get("object_prep") or {}).get("convex") or {}
    cache = (cfg.get("object_prep") or {}).get("cache_dir")
    for pair in pairs:
        hand, obj = pair.split(":")
        cands = pd.read_parquet(results / hand / obj / "candidates.parquet").head(n)
        model = load_object(results / "objects" / obj)
        hm = load_hand(REPO / cfg["hands"][hand]["sidecar"])
        variant = list(cfg["hands"][hand]["objects"][obj])[0]
        for cap in caps:
            res = convex_decomposition(model.mesh, {**convex_cfg, "max_part_vertices": cap},
                                       cache_dir=REPO / cache if cache else None)
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / "convex_parts.obj"
                path.write_text(convex_parts_text(res.parts))
                alt = ObjectModel(mesh=model.mesh, properties=model.properties, convex_path=path)
                ex = run_shard(cands, alt, hm, [variant], 0, 1, (cfg.get("simulation") or {}).get("protocol"),
                               NOMINAL_ONLY, cfg["seed"])
            ran = ex[ex["steps"] > 0]
            d = contact_offsets(cands, ex)
            voting = ex[ex["nominal"] & (ex["outcome"] != "excluded")]
            follows = compare_to_plan(voting, cands)["follows_plan"]
            rows.append({"hand": hand, "object": obj, "max_part_vertices": cap, "parts": len(res.parts),
                         "vertices": int(sum(len(p.vertices) for p in res.parts)),
                         "hausdorff_mm": round(1e3 * float(res.hausdorff.get("hausdorff", float("nan"))), 2),
                         "executions": len(voting), "stable": round(float((voting["outcome"] == "stable").mean()), 3),
                         **summarise(d), "follows_plan": round(float(follows.mean()), 3),
                         "us_per_step": round(1e6 * float(ran["step_seconds"].sum() / max(ran["steps"].sum(), 1)), 1)})
    return pd.DataFrame(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path)
    ap.add_argument("--commit", required=True, help="the commit the study (and this run) is at")
    ap.add_argument("--config", type=Path, default=REPO / "config/config.yaml")
    ap.add_argument("--rerun", nargs="+", default=None, help="hand:object pairs to run again")
    ap.add_argument("--candidates", type=int, default=40)
    ap.add_argument("--part-caps", nargs="+", type=int, default=[64, 0])
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    tol = 1e3 * MATCH_TOL
    if a.rerun:
        cfg = yaml.safe_load(a.config.read_text())
        t = rerun_table(a.results, cfg, a.rerun, a.candidates, a.part_caps)
        text = (f"# Realised against planned contacts, by physics shape\n\n`python benchmarks/contact_offsets.py "
                f"{a.results} --commit {a.commit} --rerun {' '.join(a.rerun)} --candidates {a.candidates} "
                f"--part-caps {' '.join(map(str, a.part_caps))}` (commit {a.commit}, {platform.node()}); nominal "
                f"executions of the study's candidates, the object's parts made at each `max_part_vertices` "
                f"(0: as coacd made them); `executions`: nominal, not excluded; `stable`: their share that held; `within_tol`: contacts within {tol:g} mm; `follows_plan`: executions with the planned links and every contact within {tol:g} mm.\n\n"
                + markdown_table(t) + "\n")
    else:
        per_pair, by_turn, margin, missing = study_tables(a.results)
        text = (f"# Realised against planned contacts: along the normal and across it\n\n`python "
                f"benchmarks/contact_offsets.py {a.results} --commit {a.commit}` (study of commit {a.commit}); "
                f"nominal non-excluded executions, planned contacts on links touching at the lift; `normal`: "
                f"signed, along the planned normal, which points into the object (negative: the realised point "
                f"lies outside the planned one); `within_tol`: offset within {tol:g} mm.\n\n"
                + markdown_table(per_pair) + "\n\n## By how far the finger turned from its plan\n\n"
                "The summed absolute difference of the joints from the finger's root to the contact link, "
                "realised (at the lift) against planned.\n\n" + markdown_table(by_turn) + "\n\n"
                "## Without Bullet's collision margin\n\nThe realised points as recorded, and moved "
                f"{1e3 * MARGIN:g} mm along their normal, back from the inflated surface pybullet reports onto the "
                "object's own.\n\n" + markdown_table(margin) + "\n\n"
                "## A planned link not touching at the lift, by family\n\nNominal non-excluded executions; "
                "`touching_links_mean`: links touching the object at the lift.\n\n" + markdown_table(missing) + "\n")
    if a.out:
        a.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
