"""graspqm.config: one config section -> one dataclass; and every schema default equal to the dataclass default."""

import dataclasses
import math
from pathlib import Path

import pytest
import yaml

from graspqm.config import parse_section, setting, to_config, unknown_key
from graspqm.errors import InputError
from graspqm.perturbations import Perturbations
from graspqm.planning.sampler_params import SamplerParams
from graspqm.simulation.protocol import Protocol

REPO = Path(__file__).resolve().parents[2]


@dataclasses.dataclass(frozen=True)
class Section:
    speed: float = setting(1.0, positive=True)
    tilt: float = setting(math.radians(5.0), unit="deg")
    gap_m: float = setting(0.002, unit="mm", inf=True)
    share: float = setting(0.5, high=1.0)
    offset: float = setting(0.0, low=None)
    count: int = setting(2, low=1)
    limit: int | None = None
    flag: bool = True
    tilts_deg: tuple = setting((0.0,), high=180.0)
    shares: dict | None = None
    samples: int = setting(1, low=1, section="noise")
    angle_rad: float = setting(0.1, unit="deg", section="noise")


def parse(d):
    return parse_section(Section, d, "sec", "study.yaml")


def test_keys_carry_the_config_unit_and_values_become_si():
    s = parse({"tilt_deg": 90, "gap_mm": 3, "noise": {"angle_deg": 180, "samples": 4}, "count": 3.0})
    assert s.tilt == pytest.approx(math.pi / 2) and s.gap_m == pytest.approx(0.003)
    assert s.angle_rad == pytest.approx(math.pi) and s.samples == 4
    assert s.count == 3 and isinstance(s.count, int)  # an integral number is an integer, as in the JSON schema
    assert parse({"speed": 2}).speed == 2.0 and isinstance(parse({"speed": 2}).speed, float)
    assert parse({"gap_mm": math.inf}).gap_m == math.inf
    assert parse({"offset": -1}).offset == -1.0  # low=None: any finite number
    assert parse(None) == Section() == parse({"noise": None})
    assert parse({"limit": None, "shares": {"a": 1}}).shares == {"a": 1}
    assert parse({"tilts_deg": [0, 45]}).tilts_deg == (0.0, 45.0)


def test_to_config_is_the_inverse():
    s = parse({"tilt_deg": 30, "gap_mm": 4, "noise": {"angle_deg": 10}, "tilts_deg": [90]})
    cfg = to_config(s)
    assert cfg["tilt_deg"] == pytest.approx(30) and cfg["noise"]["angle_deg"] == pytest.approx(10)
    assert cfg["tilts_deg"] == [90.0] and "tilt" not in cfg
    assert parse(cfg) == s


def test_unknown_keys_name_the_file_and_the_key_with_a_did_you_mean():
    with pytest.raises(InputError) as e:
        parse({"tilt": 5})
    assert e.value.path == "study.yaml" and e.value.key == "sec.tilt"
    assert "did you mean 'tilt_deg'?" in e.value.problem and "known keys: count, flag" in e.value.problem
    with pytest.raises(InputError, match=r"\[sec\.noise\.sample\].*did you mean 'samples'"):
        parse({"noise": {"sample": 2}})
    assert unknown_key("zzz", ["a", "b"], 3) == "unknown key (and 2 more unknown keys); known keys: a, b"


@pytest.mark.parametrize("d, key, problem", [
    ({"flag": 1}, "sec.flag", "expected true or false, got 1"),
    ({"count": True}, "sec.count", "expected an integer >= 1, got True"),
    ({"count": 1.5}, "sec.count", "expected an integer >= 1, got 1.5"),
    ({"count": 0}, "sec.count", "expected an integer >= 1, got 0"),
    ({"speed": 0}, "sec.speed", "expected a positive number, got 0"),
    ({"speed": "fast"}, "sec.speed", "expected a positive number, got 'fast'"),
    ({"tilt_deg": -1}, "sec.tilt_deg", "expected a non-negative number, got -1"),
    ({"tilt_deg": math.inf}, "sec.tilt_deg", "expected a non-negative number, got inf"),
    ({"tilt_deg": math.nan}, "sec.tilt_deg", "expected a non-negative number, got nan"),
    ({"share": 1.5}, "sec.share", "expected a number in [0, 1], got 1.5"),
    ({"tilts_deg": [0, 200]}, "sec.tilts_deg", "expected a non-empty list of numbers in [0, 180], got [0, 200]"),
    ({"tilts_deg": []}, "sec.tilts_deg", "expected a non-empty list of numbers in [0, 180], got []"),
    ({"limit": -1}, "sec.limit", "expected an integer >= 0, got -1"),  # null allowed, not below 0
    ({"shares": [1]}, "sec.shares", "expected a mapping, got [1]"),
    ({"noise": 3}, "sec.noise", "expected a mapping, got 3"),
])
def test_bad_values_name_the_key(d, key, problem):
    with pytest.raises(InputError) as e:
        parse(d)
    assert e.value.key == key and e.value.problem.startswith(problem) and e.value.path == "study.yaml"


# ------------------------------------------------------------------ the schema's defaults

#: section path in the schema -> the dataclass the workflow builds from it
SECTIONS = {("simulation", "protocol"): Protocol, ("simulation", "perturbations"): Perturbations,
            ("candidates",): SamplerParams}

#: Keys whose schema default differs from the dataclass's: none. The schema holds the defaults and the
#: dataclasses repeat them, so a library call without a config runs the study the workflow runs; a
#: default changed in one place only fails here. Keep it empty.
KNOWN_DIFFERENT = {}


def _schema_defaults(node, path):
    """(path, default) of every property under a schema node, nested objects walked."""
    for k, sub in (node.get("properties") or {}).items():
        if "properties" in sub and k not in ("families",):
            yield from _schema_defaults(sub, (*path, k))
        else:
            yield (*path, k), sub.get("default", dataclasses.MISSING)


def _at(tree, keys):
    for k in keys:
        tree = tree["properties"][k]
    return tree


def test_every_schema_key_is_a_config_key_and_every_schema_default_equals_the_dataclass_default():
    schema = yaml.safe_load((REPO / "workflow/schemas/config.schema.yaml").read_text())
    different = {}
    for where, cls in SECTIONS.items():
        ours = to_config(cls())
        for path, default in _schema_defaults(_at(schema, where), where):
            value = ours
            for k in path[len(where):]:
                assert k in value, f"schema key {'.'.join(path)} is not a {cls.__name__} config key"
                value = value[k]
            if default is dataclasses.MISSING:
                continue
            same = default == pytest.approx(value, rel=1e-12) if isinstance(value, float) else default == value
            if not same:
                different[path] = value
    assert different == KNOWN_DIFFERENT, f"schema default != dataclass default (the dataclass's shown): {different}"
