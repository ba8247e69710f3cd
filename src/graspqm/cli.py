"""The ``graspqm`` command: rank candidate grasps of a hand on a mesh with a trained model."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .errors import InputError
from .io import atomic_path
from .logs import setup_logging
from .predict import rank_grasps, resolve_tracking_uri

DEFAULT_OUT = "ranked_grasps.csv"
DEFAULT_MASS = 0.2  # kg


def _rank(args: argparse.Namespace) -> int:
    setup_logging()
    if args.out is None:
        args.out = DEFAULT_OUT
        print(f"graspqm: --out not given: writing {Path(args.out).resolve()}", file=sys.stderr)
    if args.mass is None:
        args.mass = DEFAULT_MASS
        print(f"graspqm: --mass not given: the object weighs {DEFAULT_MASS * 1000:.0f} g (recorded in its "
              "properties; the metrics and the ranking do not use it)", file=sys.stderr)
    uri = resolve_tracking_uri(args.model, args.tracking_uri)
    if args.tracking_uri is None and uri:
        print(f"graspqm: --tracking-uri not given: using {uri}", file=sys.stderr)
    ranked = rank_grasps(args.hand, args.mesh, args.model, args.thresholds, scale=args.scale, mass=args.mass,
                         n_candidates=args.n, seed=args.seed, tracking_uri=uri)
    out = Path(args.out)
    with atomic_path(out) as tmp:
        if out.suffix == ".csv":
            ranked.to_csv(tmp, index=False)
        else:
            ranked.to_parquet(tmp, index=False)
    cols = ["rank", "grasp_id", "p_success", "n_contacts", "Q_A1", "Q_D1"]
    print(ranked[cols].head(args.show).to_string(index=False))
    print(f"wrote {len(ranked)} ranked candidates to {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="graspqm", description=__doc__)
    parser.add_argument("--version", action="version", version=f"graspqm {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("rank", help="generate candidates on a mesh and rank them by predicted success")
    r.add_argument("--hand", required=True, help="the hand's sidecar YAML, e.g. config/hands/barrett/hand.yaml")
    r.add_argument("--mesh", required=True, help="object mesh (OBJ/STL/PLY)")
    r.add_argument("--scale", type=float, default=1.0, help="mesh units to metres (0.001 for millimetres)")
    r.add_argument("--mass", type=float, default=None,
                   help=f"object mass, kg (default {DEFAULT_MASS}, announced; the ranking does not use it)")
    r.add_argument("--model", required=True, help="models:/..., runs:/<run id>/<model name> or a local MLflow model folder")
    r.add_argument("--thresholds", required=True, help="results/{hand}/thresholds.parquet of the model's study")
    r.add_argument("--tracking-uri", default=None,
                   help="MLflow tracking URI (default: $MLFLOW_TRACKING_URI, else sqlite:///results/mlflow.db "
                        "when it exists here, else an error; not needed for a local model folder)")
    r.add_argument("--n", type=int, default=50, help="candidates to generate")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--out", default=None, help=f".csv or .parquet (default {DEFAULT_OUT} here, announced); "
                                                 "the only file the command writes")
    r.add_argument("--show", type=int, default=10, help="rows to print")
    r.set_defaults(func=_rank)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except InputError as e:
        print(f"graspqm: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
