"""Can the hand's own hold press each planned contact? And is the link still touching at the lift?

After the closing the hand holds by its closing rule (docs/simulation.md, "The hold"): a
``grip`` joint presses toward closing, a ``lock`` joint keeps its angle. A planned contact
can be pressed only if the gripping joints move its point into the object: this takes the
velocity of the contact point on its link when every gripping joint of its finger closes
at its rate (``graspqm.kinematics.joint_jacobian``, the rule's ``holds`` given the planned
contacts), and its cosine with the planned inward normal. ``0``: no gripping joint moves the
link (a Barrett proximal, locked by the TorqueSwitch); below 0: closing moves the point out of
the object (a fingertip that grazes past). Beside it, the share of those planned contacts
whose link touches the object at the lift, over the nominal non-excluded executions of a
finished study.

    .venv/bin/python benchmarks/press_direction.py RESULTS --commit C [--config config/config.yaml] [--out FILE.md]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from scipy.spatial.transform import Rotation

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from graspqm.hands import load_hand  # noqa: E402
from graspqm.kinematics import joint_jacobian  # noqa: E402
from graspqm.planning.closing_rule import make_rule  # noqa: E402
from graspqm.tables import markdown_table  # noqa: E402

#: Cosine bins of the pressing direction against the inward normal.
BINS = [-1.01, -1e-9, 1e-9, 0.2, 0.5, 1.01]
LABELS = ["<0: moves out", "0: locked or tangent", "0-0.2", "0.2-0.5", "0.5-1"]


def press_cosines(hand, cands: pd.DataFrame) -> pd.DataFrame:
    """One row per planned contact on a finger link: ``grasp_id, link, cos``."""
    rule = make_rule(hand)
    finger_of = {ln: fi for fi, f in enumerate(rule.fingers) for ln in f.links}
    rows = []
    for c in cands.itertuples():
        R = Rotation.from_quat([c.qx, c.qy, c.qz, c.qw]).as_matrix()  # palm -> object
        t = np.array([c.px, c.py, c.pz])
        q = np.asarray(c.q_final, dtype=float)[None]
        links = list(c.contact_links)
        pts = np.asarray(c.contact_points, dtype=float).reshape(-1, 3)
        nrm = np.asarray(c.contact_normals, dtype=float).reshape(-1, 3)
        for ln, p, n in zip(links, pts, nrm):
            if ln not in finger_of:
                continue  # the palm side presses with the arm, not a finger joint
            fi = finger_of[ln]
            f = rule.fingers[fi]
            touched = np.array([x in links for x in f.links])
            grip = np.array([h == "grip" for h in rule.holds(fi, touched)])
            p_palm = R.T @ (p - t)
            J = joint_jacobian(hand, q, ln, p_palm[None])[0]  # (3, n_q)
            v = J[:, f.q_index[grip]] @ f.rates[grip] if grip.any() else np.zeros(3)
            speed = float(np.linalg.norm(v))
            n_palm = R.T @ (n / np.linalg.norm(n))
            rows.append({"grasp_id": c.grasp_id, "link": ln, "cos": float(v @ n_palm) / speed if speed > 1e-12 else 0.0})
    return pd.DataFrame(rows, columns=["grasp_id", "link", "cos"])


def touching_at_lift(press: pd.DataFrame, cands: pd.DataFrame, execs: pd.DataFrame) -> pd.DataFrame:
    """``press`` rows repeated per nominal non-excluded execution of their candidate, with ``family``
    and ``touching`` (the link touches the object at the lift)."""
    e = execs[execs["nominal"] & (execs["outcome"] != "excluded")][["grasp_id", "realised_links"]]
    d = press.merge(e, on="grasp_id").merge(cands[["grasp_id", "family"]], on="grasp_id")
    d["touching"] = [ln in set(r) for ln, r in zip(d["link"], d["realised_links"])]
    return d.drop(columns=["realised_links"])


def table(d: pd.DataFrame) -> pd.DataFrame:
    d = d.assign(press=pd.cut(d["cos"], BINS, labels=LABELS))
    rows = []
    for (hand, fam, b), g in d.groupby(["hand", "family", "press"], observed=True, sort=True):
        rows.append({"hand": hand, "family": fam, "press_cosine": b, "planned_contacts": len(g),
                     "share_of_family": round(len(g) / int(((d["hand"] == hand) & (d["family"] == fam)).sum()), 3),
                     "touching_at_lift": round(float(g["touching"].mean()), 3)})
    return pd.DataFrame(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path)
    ap.add_argument("--commit", required=True, help="the commit the study ran at")
    ap.add_argument("--config", type=Path, default=REPO / "config/config.yaml")
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    cfg = yaml.safe_load(a.config.read_text())
    parts = []
    for name, spec in cfg["hands"].items():
        hand = load_hand(REPO / spec["sidecar"])
        for cp in sorted((a.results / name).glob("*/candidates.parquet")):
            ep = cp.parent / "executions.parquet"
            if not ep.is_file():
                continue
            cands, execs = pd.read_parquet(cp), pd.read_parquet(ep)
            parts.append(touching_at_lift(press_cosines(hand, cands), cands, execs).assign(hand=name))
    t = table(pd.concat(parts, ignore_index=True))
    text = (f"# Can the hold press the planned contact?\n\n`python benchmarks/press_direction.py {a.results} "
            f"--commit {a.commit}` (study of commit {a.commit}); planned contacts on finger links, once per nominal "
            "non-excluded execution; `press_cosine`: the cosine between the contact point's velocity when the "
            "finger's gripping joints close and the planned inward normal (0: no gripping joint moves the link); "
            "`touching_at_lift`: the link touches the object when the lift starts.\n\n" + markdown_table(t) + "\n")
    if a.out:
        a.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
