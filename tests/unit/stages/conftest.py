"""A workflow script run as Snakemake runs it, with a small fake ``snakemake`` object.

``workflow/scripts/<rule>.py`` reads the object Snakemake injects (``input``, ``output``,
``params``, ``wildcards``, ``log``) and calls ``graspqm.stages.<rules file>.run_<rule>``;
:func:`run_script` gives it the same attributes (Snakemake's own ``Namedlist``, so both
``snakemake.input.name`` and ``snakemake.log[0]`` work) and runs the script's file.
"""

from __future__ import annotations

import runpy
from pathlib import Path
from types import SimpleNamespace

import pytest
from snakemake.iocontainers import Namedlist

SCRIPTS = Path(__file__).resolve().parents[3] / "workflow" / "scripts"


def _named(d):
    return Namedlist(fromdict={k: ([str(p) for p in v] if isinstance(v, (list, tuple)) else
                                   str(v) if isinstance(v, Path) else v) for k, v in (d or {}).items()})


def fake_snakemake(*, input=None, output=None, params=None, wildcards=None, log=()):
    return SimpleNamespace(input=_named(input), output=_named(output), params=_named(params),
                           wildcards=_named(wildcards), log=Namedlist([str(p) for p in log]))


@pytest.fixture
def run_script():
    """``run_script("fit_thresholds", input=..., output=..., ...)`` runs ``workflow/scripts/fit_thresholds.py``."""

    def run(rule: str, **attrs):
        sm = fake_snakemake(**attrs)
        runpy.run_path(str(SCRIPTS / f"{rule}.py"), init_globals={"snakemake": sm})
        return sm

    return run
