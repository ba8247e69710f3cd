"""Run every benchmark in turn; each writes its table to benchmarks/results/<name>.md.

    .venv/bin/python benchmarks/run_all.py            # all
    .venv/bin/python benchmarks/run_all.py metrics    # some

Benchmarks measure speed and scale; they are not tests (nothing here fails on a number).
The figures quoted in the README come from these files.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).parent
#: (bench_<name>.py, its arguments), in order; a name picks every entry of that bench
BENCHES = [
    ("objects", []),
    ("candidates", ["--n", "100", "300", "400", "--repeat", "5", "--max-attempts", "20000",
                    "--seeds", "1", "2", "3", "4", "5"]),
    ("metrics", []),
    ("simulation", ["--set", "study", "--candidates", "30"]),
    ("simulation", ["--set", "real", "--candidates", "20"]),
    ("friction_limit", []),
    ("convex", ["--jobs", "2"]),
]


def main(names: list[str]) -> int:
    for name, args in BENCHES:
        if names and name not in names:
            continue
        cmd = [sys.executable, str(HERE / f"bench_{name}.py"), *args]
        print("$", " ".join(cmd), flush=True)
        code = subprocess.call(cmd)
        if code:
            return code
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
