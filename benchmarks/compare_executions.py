"""What a simulation change did to the executions: two runs' executions tables, trial by trial.

For a change meant to alter *how* the physics runs but not what the headline labels say
(e.g. cutting trials short where no policy scores them): run the study before and after
into two folders, then

    .venv/bin/python benchmarks/compare_executions.py RUN_A RUN_B [--out FILE.md]

Per hand x object, ``results/{hand}/{object}/executions.parquet`` of both runs joined on
the trial's identity (grasp_id, stable_pose, weight_variant, noise_draw; its ``trial``
number also depends on ``max_draws``), or on (grasp_id, trial) for tables without
those columns: rows only in one run, and among the executions that ran physics in
both, how many kept their ``outcome`` and ``failure_mode`` (the ``paper`` policy's
columns) and their ``final_outcome``; the physics steps and the time inside
``stepSimulation`` of each run. Then whether each labelled dataset
(``results/datasets/{dataset}.parquet``; their ``_labels`` and ``_excluded`` summaries
are listed too, but a new summary column is not a changed label), and per dataset whether
the clusters of both runs kept their category and what the clusters only in B are. Exit
status 1 when an
``outcome`` or ``failure_mode`` changed or a dataset's rows differ.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from graspqm.tables import markdown_table

#: A trial's identity: the same perturbation draw of the same candidate in the same pose and variant
KEY = ["grasp_id", "stable_pose", "weight_variant", "noise_draw"]
OLD_KEY = ["grasp_id", "trial"]


def compare_pair(a: pd.DataFrame, b: pd.DataFrame) -> dict:
    """One hand x object's executions of runs A and B, trial by trial."""
    key = KEY if all(c in a.columns and c in b.columns for c in KEY) else OLD_KEY
    m = a.merge(b, on=key, how="outer", suffixes=("_a", "_b"), indicator=True)
    both = m[m["_merge"] == "both"]
    ran = both[(both["steps_a"] > 0) & (both["steps_b"] > 0)]
    return {
        "only_in_a": int((m["_merge"] == "left_only").sum()),
        "only_in_b": int((m["_merge"] == "right_only").sum()),
        "ran_in_both": len(ran),
        "same_outcome": int((ran["outcome_a"] == ran["outcome_b"]).sum()),
        "same_failure_mode": int((ran["failure_mode_a"] == ran["failure_mode_b"]).sum()),
        "same_final_outcome": int((ran["final_outcome_a"] == ran["final_outcome_b"]).sum()),
        "steps_a": int(a["steps"].sum()),
        "steps_b": int(b["steps"].sum()),
        "step_s_a": float(a["step_seconds"].sum()),
        "step_s_b": float(b["step_seconds"].sum()),
    }


def compare_runs(run_a: Path, run_b: Path) -> tuple[pd.DataFrame, dict[str, bool]]:
    """Per pair rows (with a TOTAL row) and, per dataset name, whether A's and B's are identical."""
    ra, rb = run_a / "results", run_b / "results"
    rows = []
    for fa in sorted(ra.glob("*/*/executions.parquet")):
        rel = fa.relative_to(ra)
        fb = rb / rel
        if not fb.is_file():
            raise SystemExit(f"{fb}: missing (it is in {ra})")
        rows.append({"pair": f"{rel.parts[0]} x {rel.parts[1]}",
                     **compare_pair(pd.read_parquet(fa), pd.read_parquet(fb))})
    if not rows:
        raise SystemExit(f"{ra}: no results/{{hand}}/{{object}}/executions.parquet")
    table = pd.DataFrame(rows)
    total = table.drop(columns="pair").sum()
    table = pd.concat([table, pd.DataFrame([{"pair": "TOTAL", **total.to_dict()}])], ignore_index=True)
    table = table.astype({c: "int64" for c in table.columns if c != "pair" and not c.startswith("step_s")})
    datasets = {}
    for da in sorted((ra / "datasets").glob("*.parquet")):
        db = rb / "datasets" / da.name
        try:
            pd.testing.assert_frame_equal(pd.read_parquet(da), pd.read_parquet(db), check_exact=True)
            datasets[da.stem] = True
        except (AssertionError, FileNotFoundError):
            datasets[da.stem] = False
    return table, datasets


def compare_labels(run_a: Path, run_b: Path) -> pd.DataFrame:
    """Per labelled dataset: clusters in each run, whether those in both kept their category,
    and the category shares of the clusters in both and of those only in B (a change that
    labels more clusters: were the new ones like the old?)."""
    rows = []
    for da in sorted((run_a / "results" / "datasets").glob("*.parquet")):
        db = run_b / "results" / "datasets" / da.name
        if da.stem.endswith(("_labels", "_excluded")) or not db.is_file():
            continue
        a, b = pd.read_parquet(da), pd.read_parquet(db)
        if not {"grasp_id", "category"} <= set(a.columns) & set(b.columns):
            continue
        la, lb = (x.groupby("grasp_id")["category"].first() for x in (a, b))
        both, new = la.index.intersection(lb.index), lb.index.difference(la.index)
        row = {"dataset": da.stem, "clusters_a": len(la), "clusters_b": len(lb), "in_both": len(both),
               "same_category": int((la[both] == lb[both]).sum()), "only_in_a": len(la.index.difference(lb.index)),
               "only_in_b": len(new)}
        for name, labels in (("both", lb[both]), ("only_b", lb[new])):
            shares = labels.value_counts(normalize=True)
            for cat in ("robust", "fragile", "futile"):
                row[f"{cat}_{name}"] = round(float(shares.get(cat, 0.0)), 3)
        rows.append(row)
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame, datasets: dict[str, bool]) -> str:
    t = table.copy()
    t["steps_b_over_a"] = (t["steps_b"] / t["steps_a"]).round(3)
    for c in ("step_s_a", "step_s_b"):
        t[c] = t[c].round(0).astype(int)
    head = "| " + " | ".join(t.columns) + " |\n|" + "|".join("---" if c == "pair" else "---:" for c in t.columns) + "|\n"
    body = "".join("| " + " | ".join(str(v) for v in row) + " |\n" for row in t.itertuples(index=False))
    ds = ", ".join(f"{k} {'identical' if v else 'DIFFERENT'}" for k, v in datasets.items()) or "none"
    return head + body + f"\nDatasets: {ds}.\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_a", type=Path)
    ap.add_argument("run_b", type=Path)
    ap.add_argument("--out", type=Path, help="also write the Markdown here")
    args = ap.parse_args(argv)
    table, datasets = compare_runs(args.run_a, args.run_b)
    text = markdown(table, datasets)
    print(text, end="")
    labels = compare_labels(args.run_a, args.run_b)
    if len(labels):
        print("\n" + (markdown_table(labels) + "\n"), end="")
    if args.out:
        args.out.write_text(f"# Executions, {args.run_a} against {args.run_b}\n\n"
                            f"`python benchmarks/compare_executions.py {args.run_a} {args.run_b}`\n\n"
                            "## Executions\n\n" + text
                            + ("\n## Labels\n\nClusters (candidates) of each labelled dataset in run A and B; "
                               "`*_both`: category shares (in B) of the clusters in both runs, `*_only_b`: of those "
                               "only in B.\n\n" + (markdown_table(labels) + "\n") if len(labels) else ""))
    tot = table.iloc[-1]
    changed = tot["same_outcome"] != tot["ran_in_both"] or tot["same_failure_mode"] != tot["ran_in_both"]
    rows_differ = [k for k, v in datasets.items() if not v and not k.endswith(("_labels", "_excluded"))]
    return 1 if changed or rows_differ else 0


if __name__ == "__main__":
    sys.exit(main())
