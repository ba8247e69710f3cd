"""Would a check of the closed hand's contacts make the antipodal family better? Per object, how its
candidates split by the contacts the closing made, and how often each part held.

The antipodal family draws a pair whose line lies inside both friction cones, but the hand's
links then touch where they touch. Two tests of the planned contacts, for every antipodal
candidate of a finished study:

- ``cone``: two contacts inside each other's friction cone, the line between them within atan mu
  of both inward normals (``graspqm.realised.antipodal_angle``; Nguyen's two-finger force closure);
- ``opposed``: two inward normals within 2 atan mu of opposite (some squeeze direction lies in both
  cones, wherever the points are).

Per hand and object: candidates, the share passing each test, and the success rate (stable over
voting executions, the headline policy) of the candidates that pass ``cone``, that pass only
``opposed``, and that pass neither.

    .venv/bin/python benchmarks/antipodal_check.py RESULTS --commit C [--mu 0.5] [--out FILE.md]
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
from pathlib import Path

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))
sys.path.insert(0, str(REPO / "benchmarks"))

from bench_simulation import write_results  # noqa: E402
from graspqm.realised import within_antipodal  # noqa: E402
from graspqm.tables import markdown_table  # noqa: E402


def opposition_angle(normals, n: int) -> float:
    """Degrees by which the best-opposed pair of inward normals misses opposite (nan below two)."""
    N = np.asarray(normals, dtype=float).reshape(-1, 3)[:n]
    if n < 2:
        return float("nan")
    cos = -(N @ N.T)[np.triu_indices(n, 1)]
    return float(np.degrees(np.arccos(np.clip(cos.max(), -1.0, 1.0))))


def classify(cands: pd.DataFrame, mu: float) -> pd.DataFrame:
    """``grasp_id, object, cone, opposed`` for each candidate."""
    cone = math.degrees(math.atan(mu))
    return pd.DataFrame({
        "grasp_id": cands["grasp_id"].to_numpy(), "object": cands["object"].to_numpy(),
        "cone": within_antipodal(cands, cone),
        "opposed": [opposition_angle(nr, k) <= 2 * cone for nr, k in
                    zip(cands["contact_normals"], cands["n_contacts"])]})


def table(hand: str, cls: pd.DataFrame, datasets: pd.DataFrame) -> list[dict]:
    votes = datasets[datasets["binary"].isin(["stable", "unstable"])]
    stable = (votes["binary"] == "stable").groupby(votes["grasp_id"]).agg(["sum", "size"])
    c = cls.join(stable, on="grasp_id").fillna({"sum": 0, "size": 0})
    part = np.where(c["cone"], "cone", np.where(c["opposed"], "opposed_only", "neither"))
    rows = []
    for obj, g in c.groupby("object"):
        r = {"hand": hand, "object": obj, "candidates": len(g), "cone": round(float(g["cone"].mean()), 3),
             "opposed": round(float(g["opposed"].mean()), 3)}
        for name in ("cone", "opposed_only", "neither"):
            s = g[part[g.index] == name]
            r[f"success_{name}"] = round(float(s["sum"].sum() / s["size"].sum()), 3) if s["size"].sum() else float("nan")
            r[f"votes_{name}"] = int(s["size"].sum())
        rows.append(r)
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=Path)
    ap.add_argument("--commit", required=True, help="the commit the study ran at")
    ap.add_argument("--mu", type=float, default=0.5, help="friction coefficient (the metrics' mu)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    rows = []
    for ds_path in sorted((args.results / "datasets").glob("*.parquet")):
        hand = ds_path.stem
        files = sorted(args.results.glob(f"{hand}/*/candidates.parquet"))
        if not files:
            continue  # combined, *_labels, *_excluded
        cands = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
        cands = cands[cands["family"] == "antipodal"].reset_index(drop=True)
        rows += table(hand, classify(cands, args.mu), pd.read_parquet(ds_path))
    df = pd.DataFrame(rows)
    out = args.out or REPO / "benchmarks" / "results" / f"antipodal_check_{args.commit}.md"
    body = [f"# The antipodal family's candidates by their planned contacts, study of {args.commit}", "",
            f"`python benchmarks/antipodal_check.py {args.results} --commit {args.commit}` (computed on "
            f"{platform.node()}; mu {args.mu:g}: cone half-angle {math.degrees(math.atan(args.mu)):.1f} deg). "
            "`cone`: two contacts inside each other's friction cone; `opposed`: two inward normals within twice "
            "the half-angle of opposite; `success_*`: stable over voting executions (headline policy) of the "
            "candidates passing `cone`, passing only `opposed`, passing neither; `votes_*` their executions.", "",
            markdown_table(df), ""]
    write_results("\n".join(body), df, args.commit, out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
