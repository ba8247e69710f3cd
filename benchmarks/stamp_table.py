"""Copy a generated results table into benchmarks/results/ with the commit and machine that made it.

    .venv/bin/python benchmarks/stamp_table.py SOURCE.md DEST.md "how it was made"
"""

from __future__ import annotations

import platform
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    src, dest, how = (argv or sys.argv[1:])[:3]
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    text = Path(src).read_text().rstrip("\n")
    Path(dest).write_text(f"{text}\n\nFrom `{how}` at commit {commit} on {platform.node()} ({src}).\n")
    print(f"{dest} written from {src}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
