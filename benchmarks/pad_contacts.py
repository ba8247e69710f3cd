"""Where on its links a planned grasp touches: on a face, or on an edge or corner of the link.

A flat link (a parallel jaw's pad) pressed on a curved surface meets it where the surface stands
out most within the pad's outline: at an interior point only where the surface's normal there is
the pad's own; elsewhere at the pad's rim, with the surface's normal leaning from the closing
direction. This takes each planned contact on a finger link, moves it into the link's frame at the
candidate's closed joint values (``graspqm.kinematics.fk``), and counts the facets of the link's
convex hull whose plane passes within ``--tol`` (0.5 mm) of it: two or more, the contact is on the
link's rim (an edge or a corner). Per hand and family: the share of finger contacts on the rim, the
share of candidates whose best-opposed pair is within 30 deg of antipodal
(``graspqm.realised.antipodal_angle``), and that share among candidates with a rim contact
and among those without. The rim is a flat link's notion: on a curved link (the Barrett's and the
SDH's meshes, many small facets) nearly every point lies near two facet planes, hence the default
``--hands parallel_jaw``.

    .venv/bin/python benchmarks/pad_contacts.py RESULTS --commit C [--hands parallel_jaw ...] [--out FILE.md]

RESULTS: a finished run's results folder (``candidates.parquet`` per hand x object); the hands'
sidecars are read from ``config/hands/<hand>/hand.yaml``.
"""

from __future__ import annotations

import argparse
import platform
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))
sys.path.insert(0, str(REPO / "benchmarks"))

from bench_simulation import write_results  # noqa: E402
from graspqm.hands import load_hand  # noqa: E402
from graspqm.kinematics import fk  # noqa: E402
from graspqm.realised import within_antipodal  # noqa: E402
from graspqm.tables import markdown_table  # noqa: E402


def hull_planes(hand, link: str) -> np.ndarray:
    """The link's convex hull as facet planes (k, 4): unit outward normal n and offset d, n.x = d."""
    hull = hand.link_meshes(link).convex_hull
    n = np.asarray(hull.facets_normal if len(hull.facets) else hull.face_normals, dtype=float)
    origin = np.asarray(hull.facets_origin if len(hull.facets) else hull.triangles[:, 0], dtype=float)
    # faces that are in no facet (triangles alone in their plane) count too
    lone = np.setdiff1d(np.arange(len(hull.faces)), np.concatenate(hull.facets) if len(hull.facets) else [])
    n = np.vstack([n, hull.face_normals[lone]])
    origin = np.vstack([origin, hull.triangles[lone, 0]])
    return np.column_stack([n, np.sum(n * origin, axis=1)])


def contact_rows(hand, cands: pd.DataFrame, tol: float) -> pd.DataFrame:
    """One row per planned contact on a finger link: ``grasp_id, family, link, planes, rim``."""
    finger_links = {ln for f in hand.fingers.values() for ln in f.links}
    planes = {ln: hull_planes(hand, ln) for ln in finger_links}
    rows = []
    for c in cands.itertuples():
        R = Rotation.from_quat([c.qx, c.qy, c.qz, c.qw]).as_matrix()  # palm -> object
        t = np.array([c.px, c.py, c.pz])
        frames = fk(hand, np.asarray(c.q_final, dtype=float)[None])
        pts = np.asarray(c.contact_points, dtype=float).reshape(-1, 3)
        for ln, p in zip(c.contact_links, pts):
            if ln not in finger_links:
                continue
            T = frames[ln][0]  # link -> palm
            x = T[:3, :3].T @ (R.T @ (p - t) - T[:3, 3])  # the contact in the link frame
            near = int(np.sum(np.abs(planes[ln][:, :3] @ x - planes[ln][:, 3]) <= tol))
            rows.append({"grasp_id": c.grasp_id, "family": c.family, "link": ln, "planes": near, "rim": near >= 2})
    return pd.DataFrame(rows, columns=["grasp_id", "family", "link", "planes", "rim"])


def table(hand_name: str, cands: pd.DataFrame, contacts: pd.DataFrame) -> list[dict]:
    w30 = pd.Series(within_antipodal(cands), index=cands.grasp_id)
    rim = contacts.groupby("grasp_id")["rim"].any().reindex(cands.grasp_id, fill_value=False)
    rows = []
    for fam, g in cands.groupby("family"):
        ids = g.grasp_id
        c = contacts[contacts.family == fam]
        with_rim, without = ids[rim[ids].to_numpy()], ids[~rim[ids].to_numpy()]
        rows.append({"hand": hand_name, "family": fam, "candidates": len(g), "finger_contacts": len(c),
                     "on_rim": round(float(c.rim.mean()), 3) if len(c) else float("nan"),
                     "within_30deg": round(float(w30[ids].mean()), 3),
                     "candidates_with_rim_contact": len(with_rim),
                     "within_30deg_with_rim_contact": round(float(w30[with_rim].mean()), 3) if len(with_rim) else float("nan"),
                     "within_30deg_without": round(float(w30[without].mean()), 3) if len(without) else float("nan")})
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=Path)
    ap.add_argument("--commit", required=True, help="the commit whose run RESULTS holds (stamped in the output)")
    ap.add_argument("--hands", nargs="*", default=["parallel_jaw"],
                    help="hands with flat links (default: parallel_jaw); none: every hand folder with candidates")
    ap.add_argument("--tol", type=float, default=5e-4, help="m: a facet plane this close counts (default 0.5 mm)")
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results" / "pad_contacts.md")
    args = ap.parse_args(argv)
    files = sorted(args.results.glob("*/*/candidates.parquet"))
    hands = args.hands or sorted({f.parent.parent.name for f in files})
    rows = []
    for h in hands:
        hand = load_hand(REPO / "config" / "hands" / h / "hand.yaml")
        cands = pd.concat([pd.read_parquet(f) for f in files if f.parent.parent.name == h], ignore_index=True)
        rows += table(h, cands, contact_rows(hand, cands, args.tol))
        print(f"{h}: {len(cands)} candidates")
    df = pd.DataFrame(rows)
    cmd = f"benchmarks/pad_contacts.py {args.results} --commit {args.commit}"
    body = [f"# Where the planned grasps touch their links: face or rim (`{cmd}`)", "",
            f"Candidates of the run of commit {args.commit} (computed on {platform.node()}). `on_rim`: share of the planned finger contacts within "
            f"{args.tol * 1e3:g} mm of two or more facet planes of the link's convex hull (an edge or a corner); "
            "`within_30deg`: share of candidates whose best-opposed contact pair is within 30 deg of antipodal.", "",
            markdown_table(df), ""]
    write_results("\n".join(body), df, args.commit, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
