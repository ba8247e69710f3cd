"""Clusters short of min_votes, and how many more a larger max_draws would label.

A cluster (candidate) keeps drawing rounds of pose noise until it has ``min_votes``
votes under the ``paper`` policy (the executions table's ``outcome``), or until
``max_draws`` rounds. A candidate whose noisy approaches mostly collide stays short and
is left out of the datasets: a selection of the grasps with tight approaches. From a
finished study's executions this script gives, per hand x object, the clusters, how many
have fewer than ``min_votes`` votes (``under_min_votes``: the label tables'
``short_clusters`` plus ``all_excluded_clusters``), and a projection of how many would reach ``min_votes`` with a cap of R rounds:
each cluster's observed vote rate (votes / executions run) taken as its probability
per execution, ``P(Binomial(R x executions per round, rate) >= min_votes)`` summed over
clusters. The projection assumes the rate stays what the first rounds showed (the rounds
are independent draws of the same noise, so it should), and ignores that a cluster stops
drawing once it has its votes (that changes the cost, not whether it gets there).

Usage::

    .venv/bin/python benchmarks/short_clusters.py RESULTS_DIR [--min-votes 8] [--caps 16 24 32 48] [--out FILE.md]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import binom

COLUMNS = ["grasp_id", "noise_draw", "outcome", "failure_mode"]


def clusters(executions: pd.DataFrame) -> pd.DataFrame:
    """Per candidate (feasible poses only): rounds drawn, executions run, paper votes."""
    e = executions[executions["failure_mode"] != "infeasible_pose"]
    g = e.groupby("grasp_id")
    return pd.DataFrame({"rounds": g["noise_draw"].max() + 1, "executions": g.size(),
                         "votes": g["outcome"].apply(lambda s: int((s != "excluded").sum()))})


def projection(c: pd.DataFrame, min_votes: int, caps) -> dict:
    """Labelled clusters now and projected for each cap of rounds."""
    rate = c["votes"] / c["executions"]
    per_round = c["executions"] / c["rounds"]
    out = {"clusters": len(c), "under_min_votes": int((c["votes"] < min_votes).sum()),
           "median_vote_rate_of_short": float(rate[c["votes"] < min_votes].median()) if (c["votes"] < min_votes).any()
           else float("nan")}
    for cap in caps:
        n = np.floor(cap * per_round).astype(int)
        out[f"labelled_at_{cap}"] = float((1.0 - binom.cdf(min_votes - 1, n, rate)).sum())
    return out


def run(results: Path, min_votes: int, caps) -> pd.DataFrame:
    rows = []
    for f in sorted(results.glob("*/*/executions.parquet")):
        hand, obj = f.parts[-3], f.parts[-2]
        rows.append({"hand": hand, "object": obj,
                     **projection(clusters(pd.read_parquet(f, columns=COLUMNS)), min_votes, caps)})
    if not rows:
        raise SystemExit(f"{results}: no {{hand}}/{{object}}/executions.parquet")
    df = pd.DataFrame(rows)
    for hand, g in df.groupby("hand", sort=True):
        tot = g.drop(columns=["hand", "object"]).sum(numeric_only=True)
        tot["median_vote_rate_of_short"] = float("nan")
        rows.append({"hand": hand, "object": "all", **tot.to_dict()})
    return pd.DataFrame(rows)


def markdown(df: pd.DataFrame) -> str:
    def cell(col, v):
        if isinstance(v, str):
            return v
        if np.isnan(v):
            return ""
        return f"{v:.2f}" if col.endswith("rate_of_short") else f"{v:.0f}"  # projected counts: whole clusters
    head = "| " + " | ".join(df.columns) + " |\n|" + "|".join("---" if c in ("hand", "object") else "---:"
                                                           for c in df.columns) + "|\n"
    return head + "".join("| " + " | ".join(cell(c, v) for c, v in zip(df.columns, r)) + " |\n"
                          for r in df.itertuples(index=False))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path, help="a finished study's results/ folder")
    ap.add_argument("--min-votes", type=int, default=8)
    ap.add_argument("--caps", type=int, nargs="+", default=[16, 24, 32, 48])
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    df = run(args.results, args.min_votes, args.caps)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).parent).stdout.strip()
    text = (f"# Short clusters and max_draws\n\nFrom `{args.results}` (min_votes {args.min_votes}; script at commit "
            f"{commit}): `labelled_at_R` is the projected number of clusters with at least min_votes `paper` votes "
            f"within R rounds (benchmarks/short_clusters.py).\n\n" + markdown(df))
    if args.out:
        args.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
