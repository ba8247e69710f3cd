"""The workflow config checked before any job runs: schema errors summarised, cross-references resolved.

The ``Snakefile`` calls :func:`validate_config` and then :func:`check_config` when it
loads, so ``snakemake -n`` already stops on a bad config, with one short message naming
the config file and the key at fault, instead of a job failing after others have run.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .config import unknown_key
from .errors import InputError
from .hands import load_hand
from .io import read_yaml
from .perturbations import Perturbations
from .planning.sampler_params import SamplerParams
from .simulation.protocol import Protocol

#: Schema errors listed in one message; the rest are counted.
MAX_LISTED = 5


def _key(path: Sequence[Any]) -> str:
    return ".".join(str(p) for p in path) or "<top level>"


def _short(text: str, n: int = 160) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= n else text[: n - 3] + "..."


def describe_schema_error(error) -> tuple[str, str]:
    """``(key, problem)`` of one ``jsonschema.ValidationError``, in a line (never the whole schema)."""
    key = _key(error.absolute_path)
    if error.validator == "additionalProperties" and isinstance(error.instance, Mapping):
        known = sorted(error.schema.get("properties", {}))
        extra = [k for k in error.instance if k not in known]
        if extra:
            return _key([*error.absolute_path, extra[0]]), unknown_key(extra[0], known, len(extra))
    if error.validator == "oneOf" and isinstance(error.schema.get("oneOf"), list):
        options = [" or ".join(o.get("required", [])) for o in error.schema["oneOf"] if o.get("required")]
        if options:
            return key, f"give exactly one of {' or '.join(options)}"
    if error.validator == "propertyNames":
        return key, f"name {error.instance!r} is not allowed: {_short(error.message)}"
    return key, _short(error.message)


def validate_config(config: Mapping[str, Any], schema_path: str | os.PathLike,
                    config_file: str | os.PathLike) -> None:
    """Check ``config`` against the JSON schema; raise one short :class:`InputError` listing the errors.

    Raises
    ------
    InputError
        Naming ``config_file`` and the first key at fault; at most :data:`MAX_LISTED`
        errors are listed, one line each, the rest counted.
    """
    import jsonschema

    schema = read_yaml(schema_path)
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(dict(config)), key=lambda e: [str(p) for p in e.absolute_path])
    if not errors:
        return
    described = [describe_schema_error(e) for e in errors]
    lines = [f"[{k}] {p}" for k, p in described[:MAX_LISTED]]
    if len(described) > MAX_LISTED:
        lines.append(f"... and {len(described) - MAX_LISTED} more")
    n = len(described)
    raise InputError(config_file, f"{n} config error{'s' if n > 1 else ''} (schema {Path(schema_path).name}):\n  "
                     + "\n  ".join(lines), key=described[0][0])


def _names(values) -> str:
    return ", ".join(sorted(map(str, values))) or "none"


def check_config(config: Mapping[str, Any], config_file: str | os.PathLike,
                 resolve: Callable[[str], str] = str, load_hands: bool = True) -> None:
    """Check every cross-reference of a (schema-valid) config, and load every hand.

    Objects under a hand must be defined under ``objects``, with the weight variants the
    hand lists; the objects' meshes and the hands' sidecars must exist; the protocol,
    perturbations and candidates sections (each hand's overrides on top) must parse; pooled datasets
    and the models section must name known hands and datasets; every hand's sidecar and
    URDF must pass :func:`graspqm.hands.load_hand`.

    Parameters
    ----------
    config : the config, defaults filled in
    config_file : the file it came from (named in every error)
    resolve : maps a config path to the path to open (the workflow's ``repo_path``)
    load_hands : load and check every hand (sidecar + URDF)

    Raises
    ------
    InputError
        Naming ``config_file`` and the key at fault.
    """
    objects = config.get("objects") or {}
    hands = config.get("hands") or {}

    def fail(key: str, problem: str):
        raise InputError(config_file, problem, key=key)

    used = set()
    for hand, entry in hands.items():
        for obj, variants in (entry.get("objects") or {}).items():
            key = f"hands.{hand}.objects.{obj}"
            if obj not in objects:
                fail(key, f"object {obj!r} is not defined under `objects` (defined: {_names(objects)})")
            used.add(obj)
            defined = (objects[obj].get("variants") or {})
            for v in variants or []:
                if v not in defined:
                    fail(key, f"weight variant {v!r} is not defined under objects.{obj}.variants "
                              f"(defined: {_names(defined)})")
            if not variants:
                fail(key, f"no weight variant given; list some of {_names(defined)}")
    for obj in sorted(used):
        mesh = resolve(objects[obj]["mesh"])
        if not Path(mesh).is_file():
            fail(f"objects.{obj}.mesh", f"mesh file {mesh} not found")
    datasets = {h: [h] for h in hands}
    for name, members in (config.get("datasets") or {}).items():
        for h in members:
            if h not in hands:
                fail(f"datasets.{name}", f"hand {h!r} is not defined under `hands` (defined: {_names(hands)})")
        datasets[name] = members
    if not config.get("datasets") and len(hands) > 1:
        datasets["combined"] = list(hands)
    models = config.get("models") or {}
    for k in ("table1_dataset", "table2_dataset"):
        if models.get(k) and models[k] not in datasets:
            fail(f"models.{k}", f"dataset {models[k]!r} is not one of this study's: {_names(datasets)}")
    for d in models.get("beyond_datasets") or []:
        if d not in datasets:
            fail("models.beyond_datasets", f"dataset {d!r} is not one of this study's: {_names(datasets)}")
    # The sections the stages parse (graspqm.config): a key the schema lets through (protocol's are open)
    # or a bound it does not know stops here, naming the file, not in the first job that reads it.
    simulation = config.get("simulation") or {}
    try:
        Protocol.from_dict(simulation.get("protocol"), config_file)
        Perturbations.from_dict(simulation.get("perturbations"), config_file)
        for entry in hands.values():
            SamplerParams.from_config({**(config.get("candidates") or {}), **(entry.get("candidates") or {})},
                                      config_file)
    except InputError as e:
        raise InputError(config_file, e.problem, key=e.key) from None  # raised here: a short traceback
    for hand, entry in hands.items():
        sidecar = resolve(entry["sidecar"])
        key = f"hands.{hand}.sidecar"
        if not Path(sidecar).is_file():
            fail(key, f"sidecar file {sidecar} not found")
        if load_hands:
            try:
                load_hand(sidecar)
            except InputError as e:
                fail(key, f"hand {hand!r}: {e}")


#: A config path with this prefix names a file of the model collection pybullet ships (pybullet_data):
#: real object models that are not our stand-ins (config/real_objects.yaml).
PYBULLET_DATA = "pybullet_data://"


def config_path(p: str, repo: str | os.PathLike) -> str:
    """A config path as the workflow opens it: absolute as is; relative to the working directory
    if it exists there, else to the repository; ``pybullet_data://<file>`` inside pybullet_data."""
    if str(p).startswith(PYBULLET_DATA):
        import pybullet_data  # noqa: PLC0415  (pybullet only where a config asks for its models)

        return str(Path(pybullet_data.getDataPath()) / str(p)[len(PYBULLET_DATA):])
    q = Path(p)
    if q.is_absolute() or q.exists():
        return str(q)
    return str(Path(repo) / q)
