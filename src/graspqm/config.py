"""One config section -> one frozen dataclass, declared once on the dataclass's fields.

A section (``simulation.protocol``, ``simulation.perturbations``, ``candidates``) is read by
:func:`parse_section` and written back by :func:`to_config`. What a field accepts is its
annotation (``bool``, ``int``, ``float``, ``tuple`` of floats, ``dict``; ``X | None`` also
takes null) and its :func:`setting` metadata:

- ``unit``: the config's unit, ``"deg"`` or ``"mm"`` (:data:`UNITS`); the field holds SI
  (radians, metres) and its config key carries the unit (``rest_tilt`` -> ``rest_tilt_deg``,
  ``hold_settled_m`` -> ``hold_settled_mm``, ``rotation_rad`` -> ``rotation_deg``);
- bounds, in config units: numbers are finite and at least ``low`` (0 unless a field says
  otherwise), above it when ``positive``, at most ``high``; ``inf`` lets +inf through;
- ``section``: the field lives in a nested mapping of the section (``pose_noise.samples``).

Every error is an :class:`~graspqm.errors.InputError` naming the source file and the
section's key; an unknown key gets a did-you-mean. Defaults stay the dataclass's: a key
the section leaves out is not passed.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import types
import typing
from collections.abc import Mapping
from typing import Any

from .errors import InputError

#: Config unit -> factor to SI, and the suffix an SI field name drops for it.
UNITS = {"deg": math.pi / 180.0, "mm": 1e-3}
_SI_SUFFIX = {"deg": "_rad", "mm": "_m"}
#: The metadata of a field declared without :func:`setting`.
_PLAIN = {"unit": None, "low": 0.0, "positive": False, "high": None, "inf": False, "section": None}


def setting(default: Any = dataclasses.MISSING, *, unit: str | None = None, low: float | None = 0.0,
            positive: bool = False, high: float | None = None, inf: bool = False,
            section: str | None = None) -> Any:
    """A dataclass field with its config metadata (see the module docstring)."""
    if unit is not None and unit not in UNITS:
        raise ValueError(f"unknown unit {unit!r}; expected one of {sorted(UNITS)}")
    return dataclasses.field(default=default, metadata={**_PLAIN, "unit": unit, "low": low, "positive": positive,
                                                        "high": high, "inf": inf, "section": section})


def config_key(f: dataclasses.Field) -> str:
    """The config key of a field: its name, with the config unit as suffix when it has one."""
    unit = f.metadata.get("unit")
    if unit is None:
        return f.name
    name = f.name.removesuffix(_SI_SUFFIX[unit])
    return f"{name}_{unit}"


def unknown_key(key: str, known, n_unknown: int = 1) -> str:
    """The problem text of an unknown key: a did-you-mean, then every known key."""
    known = sorted(map(str, known))
    close = difflib.get_close_matches(str(key), known, n=1)
    hint = f"did you mean {close[0]!r}? " if close else ""
    more = f" (and {n_unknown - 1} more unknown keys)" if n_unknown > 1 else ""
    return f"unknown key{more}; {hint}known keys: {', '.join(known)}"


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _kind(cls: type, f: dataclasses.Field) -> tuple[type, bool]:
    """(base type, takes None) of a field's annotation."""
    hint = _hints(cls)[f.name]
    args = typing.get_args(hint)
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        base = [a for a in args if a is not type(None)]
        return typing.get_origin(base[0]) or base[0], len(base) < len(args)
    return typing.get_origin(hint) or hint, False


def _number(m: Mapping[str, Any]) -> str:
    """What a number field takes, for its error message: "a non-negative number", "a number in [0, 1]"."""
    if m["high"] is None and m["low"] == 0:
        return "a positive number" if m["positive"] else "a non-negative number"
    return f"a number{_range(m)}"


def _range(m: Mapping[str, Any]) -> str:
    low, high = m["low"], m["high"]
    if high is not None and low is None:
        return f" <= {high:g}"
    if high is not None:
        return f" in {'(' if m['positive'] else '['}{low:g}, {high:g}]"
    if low is None:
        return ""
    if m["positive"]:
        return f" > {low:g}"
    return f" >= {low:g}"


def _number_ok(v: Any, m: Mapping[str, Any]) -> bool:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
        return False
    if math.isinf(v) and not (m["inf"] and v > 0):
        return False
    low, high = m["low"], m["high"]
    return ((low is None or (v > low if m["positive"] else v >= low))
            and (high is None or v <= high))


def _value(cls: type, f: dataclasses.Field, v: Any, source, key: str) -> Any:
    """A config value checked against its field and converted to it (SI units)."""
    base, nullable = _kind(cls, f)
    m = f.metadata or _PLAIN
    if v is None and nullable:
        return None
    if base is bool:
        if not isinstance(v, bool):
            raise InputError(source, f"expected true or false, got {v!r}", key=key)
        return v
    if base is int:
        if not _number_ok(v, m) or v != int(v):
            raise InputError(source, f"expected an integer{_range(m)}, got {v!r}", key=key)
        return int(v)
    if base is float:
        if not _number_ok(v, m):
            raise InputError(source, f"expected {_number(m)}, got {v!r}", key=key)
        return float(v) * UNITS[m["unit"]] if m["unit"] else float(v)
    if base is tuple:
        if not isinstance(v, (list, tuple)) or not v or not all(_number_ok(x, m) for x in v):
            raise InputError(source, f"expected a non-empty list of numbers{_range(m)}, got {v!r}", key=key)
        return tuple(float(x) * UNITS[m["unit"]] if m["unit"] else float(x) for x in v)
    if base is dict:
        if not isinstance(v, Mapping):
            raise InputError(source, f"expected a mapping, got {v!r}", key=key)
        return dict(v)
    raise TypeError(f"{cls.__name__}.{f.name}: no config reading for {base!r}")


def _layout(cls: type) -> dict[str | None, dict[str, dataclasses.Field]]:
    """Nested section (None: the top) -> config key -> field."""
    out: dict[str | None, dict[str, dataclasses.Field]] = {None: {}}
    for f in dataclasses.fields(cls):
        out.setdefault(f.metadata.get("section"), {})[config_key(f)] = f
    return out


def parse_section(cls: type, d: Mapping[str, Any] | None, section: str, source=None):
    """``cls`` from the config mapping ``d`` of ``section`` (null: every default).

    Raises
    ------
    InputError
        Naming ``source`` and the key (``section.key``): an unknown key (with a
        did-you-mean), a value of the wrong type or out of its bounds.
    """
    layout = _layout(cls)
    kwargs: dict[str, Any] = {}

    def read(mapping: Any, sub: str | None) -> None:
        where = section if sub is None else f"{section}.{sub}"
        if mapping is None:
            return
        if not isinstance(mapping, Mapping):
            raise InputError(source, f"expected a mapping, got {mapping!r}", key=where)
        fields = layout[sub]
        known = set(fields) | ({s for s in layout if s is not None} if sub is None else set())
        unknown = [k for k in mapping if k not in known]
        if unknown:
            raise InputError(source, unknown_key(unknown[0], known, len(unknown)), key=f"{where}.{unknown[0]}")
        for k, v in mapping.items():
            if k in fields:
                kwargs[fields[k].name] = _value(cls, fields[k], v, source, f"{where}.{k}")
            else:
                read(v, k)

    read(d, None)
    return cls(**kwargs)


def to_config(obj: Any) -> dict[str, Any]:
    """The inverse of :func:`parse_section`: the config keys of a dataclass, in config units."""
    out: dict[str, Any] = {}
    for sub, fields in _layout(type(obj)).items():
        target = out if sub is None else out.setdefault(sub, {})
        for k, f in fields.items():
            v = getattr(obj, f.name)
            unit = f.metadata.get("unit")
            if isinstance(v, tuple):
                v = [x / UNITS[unit] for x in v] if unit else list(v)
            elif unit and v is not None:
                v = v / UNITS[unit]
            target[k] = v
    return out
