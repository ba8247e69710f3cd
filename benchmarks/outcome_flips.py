"""How reproducible are the executions? Compare two results folders of the same config.

Usage::

    .venv/bin/python benchmarks/outcome_flips.py RESULTS_A RESULTS_B [--out benchmarks/results/outcome_flips.md]
    .venv/bin/python benchmarks/outcome_flips.py RESULTS --chaos --hand barrett --object bottle_047 \
        --configfile config/tiny.yaml [--n 16] [--out benchmarks/results/outcome_chaos.md]

``--chaos`` measures how chaotic the physics is: the pair's candidates are simulated
twice, as they are and moved by 1 nm along x (far below any physical meaning, the size
of a different float rounding), and the same comparison is made.

For every hand x object pair present in both (``{hand}/{object}/executions.parquet``) it
reports: the convex parts of the object byte-identical or not (``objects/{object}/
convex_parts.obj``, the first suspect when two machines differ), the candidates identical
or not, the executions matched on (grasp_id, trial), and the share of matched physics
executions whose ``outcome`` (paper policy) or ``final_outcome`` differs, and the share of
clusters whose category differs (paper policy, every vote). Executions present in one run
only (a redraw one run needed and the other not) are counted too. The README's
reproducibility figure is this script's output, never typed.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd


def _category(ex: pd.DataFrame) -> pd.Series:
    v = ex[ex["outcome"] != "excluded"]
    s = (v["outcome"] == "stable").groupby(v["grasp_id"]).agg(["sum", "size"])
    return pd.Series(["robust" if a == n else "futile" if a == 0 else "fragile" for a, n in zip(s["sum"], s["size"])],
                     index=s.index)


def compare(a: Path, b: Path) -> pd.DataFrame:
    rows = []
    for fa in sorted(a.glob("*/*/executions.parquet")):
        hand, obj = fa.parent.parent.name, fa.parent.name
        fb = b / hand / obj / "executions.parquet"
        if not fb.is_file():
            continue
        ea, eb = pd.read_parquet(fa), pd.read_parquet(fb)
        ca, cb = a / "objects" / obj / "convex_parts.obj", b / "objects" / obj / "convex_parts.obj"
        same_parts = ca.is_file() and cb.is_file() and ca.read_bytes() == cb.read_bytes()
        cand_a, cand_b = fa.parent / "candidates.parquet", fb.parent / "candidates.parquet"
        same_cands = cand_a.is_file() and cand_b.is_file() and pd.read_parquet(cand_a).equals(pd.read_parquet(cand_b))
        rows.append(compare_pair(hand, obj, ea, eb, same_parts, same_cands))
    return with_total(pd.DataFrame(rows))


def compare_pair(hand, obj, ea, eb, same_parts, same_cands) -> dict:
    """One row: the executions of one pair in two runs, matched on (grasp_id, trial)."""
    keys = ["grasp_id", "trial"]
    m = ea.merge(eb, on=keys, suffixes=("_a", "_b"))
    phys = m[m["failure_mode_a"] != "infeasible_pose"]
    cat_a, cat_b = _category(ea), _category(eb)
    both = cat_a.index.intersection(cat_b.index)
    return {
        "hand": hand, "object": obj, "convex_parts_identical": same_parts, "candidates_identical": same_cands,
        "physics_executions": len(phys),
        "only_in_one_run": len(ea) + len(eb) - 2 * len(m),
        "outcome_flips": int((phys["outcome_a"] != phys["outcome_b"]).sum()),
        "outcome_flip_share": float((phys["outcome_a"] != phys["outcome_b"]).mean()) if len(phys) else float("nan"),
        "final_outcome_flip_share": float((phys["final_outcome_a"] != phys["final_outcome_b"]).mean())
        if "final_outcome_a" in phys and len(phys) else float("nan"),
        "clusters": len(both),
        "category_flip_share": float((cat_a[both] != cat_b[both]).mean()) if len(both) else float("nan"),
    }


def with_total(out: pd.DataFrame) -> pd.DataFrame:
    """``out`` and an ``all`` row."""
    if len(out):
        n = out["physics_executions"].sum()
        total = {"hand": "all", "object": "", "convex_parts_identical": bool(out["convex_parts_identical"].all()),
                 "candidates_identical": bool(out["candidates_identical"].all()), "physics_executions": n,
                 "only_in_one_run": int(out["only_in_one_run"].sum()), "outcome_flips": int(out["outcome_flips"].sum()),
                 "outcome_flip_share": float(out["outcome_flips"].sum() / n) if n else float("nan"),
                 "final_outcome_flip_share": float((out["final_outcome_flip_share"] * out["physics_executions"]).sum() / n)
                 if n else float("nan"),
                 "clusters": int(out["clusters"].sum()),
                 "category_flip_share": float((out["category_flip_share"] * out["clusters"]).sum()
                                              / max(out["clusters"].sum(), 1))}
        out = pd.concat([out, pd.DataFrame([total])], ignore_index=True)
    return out


def chaos(results: Path, hand_name: str, obj_name: str, configfile: Path, n: int | None, shift: float = 1e-9):
    """The pair simulated twice, the candidates as they are and moved by ``shift`` m along x."""
    import yaml

    from graspqm.hands import load_hand
    from graspqm.objects import load_object
    from graspqm.simulation.shard import run_shard

    repo = Path(__file__).resolve().parents[1]
    cfg = yaml.safe_load(configfile.read_text())
    sim = cfg.get("simulation", {})
    hc = cfg["hands"][hand_name]
    side = Path(hc["sidecar"])
    hand = load_hand(side if side.is_absolute() else repo / side)
    obj = load_object(results / "objects" / obj_name)
    cands = pd.read_parquet(results / hand_name / obj_name / "candidates.parquet").sort_values("candidate")
    if n:
        cands = cands.head(n)
    moved = cands.copy()
    moved["px"] = moved["px"] + shift
    args = (obj, hand, hc["objects"][obj_name], 0, 1, sim.get("protocol"), sim.get("perturbations"),
            int(cfg.get("seed", 0)))
    policy = sim.get("exclusion_policy", "paper")
    ea = run_shard(cands, *args, exclusion_policy=policy)
    eb = run_shard(moved, *args, exclusion_policy=policy)
    return with_total(pd.DataFrame([compare_pair(hand_name, obj_name, ea, eb, True, False)]))


def main(argv=None) -> pd.DataFrame:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path, help="results folder of run A")
    ap.add_argument("b", type=Path, nargs="?", help="results folder of run B")
    ap.add_argument("--chaos", action="store_true", help="rerun one pair of A with its candidates moved by 1 nm")
    ap.add_argument("--hand")
    ap.add_argument("--object")
    ap.add_argument("--configfile", type=Path)
    ap.add_argument("--n", type=int, help="first n candidates only (--chaos)")
    ap.add_argument("--shift", type=float, default=1e-9, help="m the candidates move along x (--chaos; 1 nm)")
    ap.add_argument("--out", type=Path, help="write the table here as Markdown")
    ap.add_argument("--note", default="", help="a line saying what the two runs were")
    args = ap.parse_args(argv)
    if args.chaos:
        table = chaos(args.a, args.hand, args.object, args.configfile, args.n, args.shift)
        args.b = f"--chaos --hand {args.hand} --object {args.object} --configfile {args.configfile} --shift {args.shift}"
    else:
        table = compare(args.a, args.b)
    from graspqm.tables import markdown_table

    md = markdown_table(table.round(4))
    print(md)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(f"# Outcome flips between two runs\n\n{args.note}\n\n{md}\n\n*Generated by "
                            f"`benchmarks/outcome_flips.py {args.a} {args.b}`.*\n")
    return table


if __name__ == "__main__":
    main()
