"""Power candidates by the number of fingers touching: force closure and labels (one study).

A power grasp should wrap: the palm side on the object and fingers around it. This counts,
per hand and per number of distinct fingers in contact, the power-family candidates of a
finished study, the share of them in force closure (``metrics.parquet``) and the Robust /
Fragile / Futile shares of their clusters (``datasets/{hand}.parquet``). The palm side and
the fingers are the hand summary's (``results/hands/{hand}/hand.json``). A second table splits
them by opposition: how far apart (deg) the contact normals of the two widest-apart fingers are,
seen along the approach (the planner's wrap test, docs/candidates.md "The fingers wrap").

Usage::

    .venv/bin/python benchmarks/power_fingers.py RUN_DIR [--out FILE.md]

RUN_DIR holds ``results/``; the output names the commit given by ``--commit``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from graspqm.planning.families import wrap_opposition_deg  # noqa: E402
from graspqm.tables import markdown_table  # noqa: E402


#: Opposition bins (deg) of the widest pair of fingers seen along the approach
#: (:func:`graspqm.planning.families.wrap_opposition_deg`; "none": fewer than two fingers across it).
OPPOSITION_BINS = [-1.5, 0.0, 90.0, 120.0, 150.0, 180.001]
OPPOSITION_LABELS = ["none", "0-90", "90-120", "120-150", "150-180"]


def power_fingers(results: Path, by: tuple[str, ...] = ("fingers_touching",)) -> pd.DataFrame:
    """``hand, *by, candidates, force_closure, robust, fragile, futile`` over the power candidates of
    every hand x object in ``results``; ``by`` among ``fingers_touching`` and ``opposition`` (the bin of
    the widest angle between two fingers' contact normals seen along the approach)."""
    rows = []
    for hj in sorted((results / "hands").glob("*/hand.json")):
        h = json.loads(hj.read_text())
        hand = h["name"]
        finger = {ln: f for f, spec in h["fingers"].items() for ln in spec["links"]}
        cands = [pd.read_parquet(p) for p in sorted((results / hand).glob("*/candidates.parquet"))]
        if not cands:
            continue
        c = pd.concat(cands, ignore_index=True)
        c = c[c["family"] == "power"]
        fc = pd.concat([pd.read_parquet(p, columns=["grasp_id", "force_closure"])
                        for p in sorted((results / hand).glob("*/metrics.parquet"))]).set_index("grasp_id")
        ds = pd.read_parquet(results / "datasets" / f"{hand}.parquet", columns=["grasp_id", "weight_variant", "category"])
        cat = ds.drop_duplicates(["grasp_id", "weight_variant"])
        c = c.assign(fingers_touching=[len({finger[ln] for ln in links if ln in finger}) for links in c["contact_links"]],
                     force_closure=c["grasp_id"].map(fc["force_closure"]).astype(float))
        if "opposition" in by:
            axis = np.asarray(h["approach_axis"], dtype=float)
            R = Rotation.from_quat(c[["qx", "qy", "qz", "qw"]].to_numpy()).as_matrix()
            deg = [wrap_opposition_deg(np.reshape(n, (-1, 3)), [finger.get(ln) for ln in links], Rk @ axis)
                   for n, links, Rk in zip(c["contact_normals"], c["contact_links"], R)]
            c = c.assign(opposition=pd.cut(deg, OPPOSITION_BINS, labels=OPPOSITION_LABELS, right=False))
        by = list(by)
        cl = cat.merge(c[["grasp_id", *by]], on="grasp_id")
        shares = cl.groupby(by, observed=True)["category"].value_counts(normalize=True).unstack(fill_value=0.0)
        shares = shares.reindex(columns=["robust", "fragile", "futile"], fill_value=0.0)
        g = c.groupby(by, observed=True).agg(candidates=("grasp_id", "size"), force_closure=("force_closure", "mean"))
        rows.append(g.join(shares).reset_index().assign(hand=hand))
    out = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame()
    return out[["hand", *by, "candidates", "force_closure", "robust", "fragile", "futile"]]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--commit", required=True, help="the commit the study ran at")
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    t = power_fingers(a.run / "results")
    o = power_fingers(a.run / "results", by=("fingers_touching", "opposition"))
    text = (f"# Power candidates by fingers touching, study of {a.commit}\n\n"
            f"`python benchmarks/power_fingers.py {a.run} --commit {a.commit}`\n\n"
            + markdown_table(t.round(3)) + "\n\n"
            "## By opposition\n\nThe widest angle (deg) between two fingers' contact normals seen along the "
            "approach (`graspqm.planning.families.wrap_opposition_deg`; none: fewer than two fingers have a "
            "normal across it).\n\n" + markdown_table(o.round(3)) + "\n")
    if a.out:
        a.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
