"""Power candidates by the number of fingers touching: force closure and labels (one study).

A power grasp should wrap: the palm side on the object and fingers around it. This counts,
per hand and per number of distinct fingers in contact, the power-family candidates of a
finished study, the share of them in force closure (``metrics.parquet``) and the Robust /
Fragile / Futile shares of their clusters (``datasets/{hand}.parquet``). The palm side and
the fingers are the hand summary's (``results/hands/{hand}/hand.json``).

Usage::

    .venv/bin/python benchmarks/power_fingers.py RUN_DIR [--out FILE.md]

RUN_DIR holds ``results/``; the output names the commit given by ``--commit``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from graspqm.tables import markdown_table  # noqa: E402


def power_fingers(results: Path) -> pd.DataFrame:
    """``hand, fingers_touching, candidates, force_closure, robust, fragile, futile`` over the power
    candidates of every hand x object in ``results``."""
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
        cl = cat.merge(c[["grasp_id", "fingers_touching"]], on="grasp_id")
        shares = cl.groupby("fingers_touching")["category"].value_counts(normalize=True).unstack(fill_value=0.0)
        shares = shares.reindex(columns=["robust", "fragile", "futile"], fill_value=0.0)
        g = c.groupby("fingers_touching").agg(candidates=("grasp_id", "size"), force_closure=("force_closure", "mean"))
        rows.append(g.join(shares).reset_index().assign(hand=hand))
    out = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame()
    return out[["hand", "fingers_touching", "candidates", "force_closure", "robust", "fragile", "futile"]]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--commit", required=True, help="the commit the study ran at")
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    t = power_fingers(a.run / "results")
    text = (f"# Power candidates by fingers touching, study of {a.commit}\n\n"
            f"`python benchmarks/power_fingers.py {a.run} --commit {a.commit}`\n\n"
            + markdown_table(t.round(3)) + "\n")
    if a.out:
        a.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
