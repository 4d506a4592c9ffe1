"""Key paths and overrides (io/keypaths.py): parsing, setting exactly the named value, errors naming the override."""

import copy
import tomllib

import pytest

from lmesim.io.keypaths import (
    Override,
    OverrideError,
    apply_overrides,
    get_value,
    normalise_overrides,
    parse_assignment,
    parse_path,
)

RAW = tomllib.loads("""
[case]
name = "c"
[material]
young_Pa = 1.0
[initial]
velocity_m_s = [0.0, -227.0]
[[bc]]
type = "rigid_platen"
name = "ram"
force_N = {times_s = [0.0, 1.0], values = [0.0, -5.0]}
[[bc]]
type = "convection"
h_W_m2K = 15.0
[[phase]]
name = "friction"
end_s = 12.0
""")


def _set(*assignments):
    raw = copy.deepcopy(RAW)
    return apply_overrides(raw, [parse_assignment(a) for a in assignments])


def _diff(a, b, path=""):
    """Every leaf path where two parsed files differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _diff(a.get(k), b.get(k), f"{path}.{k}" if path else k)
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in _diff(x, y, f"{path}[{i}]")]
    return [] if a == b else [path]


@pytest.mark.parametrize("assignment, changed, value", [
    ("material.young_Pa=2.1e11", "material.young_Pa", 2.1e11),  # a scalar
    ("initial.velocity_m_s[1]=-150", "initial.velocity_m_s[1]", -150),  # an array entry
    ("bc[ram].force_N.values=[0, -7.5]", "bc[0].force_N.values[1]", [0, -7.5]),  # a named [[bc]]'s table
    ("bc[ram].force_N.values[1]=-9.0", "bc[0].force_N.values[1]", -9.0),
    ("bc[1].h_W_m2K=20.0", "bc[1].h_W_m2K", 20.0),  # an unnamed [[bc]] by position
    ("phase[friction].end_s=10.0", "phase[0].end_s", 10.0),  # a named [[phase]]
    ('bc["ram"].force_N.values[-1]=-1.0', "bc[0].force_N.values[1]", -1.0),
])
def test_an_override_changes_exactly_the_named_key(assignment, changed, value):
    raw = _set(assignment)
    assert _diff(RAW, raw) == [changed]
    path = assignment.split("=", 1)[0]
    assert get_value(raw, path) == value


def test_a_table_merges_and_a_missing_section_is_created():
    raw = _set("bc[ram].force_N={values = [1.0, 2.0]}", "checkpoint.every_steps=5", "bc[1]={h_W_m2K = 30.0}")
    assert raw["bc"][1] == {"type": "convection", "h_W_m2K": 30.0}  # an entry of an array of tables merges too
    assert raw["bc"][0]["force_N"] == {"times_s": [0.0, 1.0], "values": [1.0, 2.0]}
    assert raw["checkpoint"] == {"every_steps": 5}
    assert _set("material.poisson=0.3")["material"]["poisson"] == 0.3  # a new key: the validation judges it


@pytest.mark.parametrize("text, value", [
    ("a.b=2.1e11", 2.1e11), ("a.b=3", 3), ("a.b=true", True), ('a.b="x y"', "x y"), ("a.b=fbar", "fbar"),
    ("a.b=[1, 2]", [1, 2]), ("a.b={times_s = [0.0], values = [1.0]}", {"times_s": [0.0], "values": [1.0]}),
    ("a.b = nan", "nan"),
])
def test_values_are_toml_and_a_bare_word_is_a_string(text, value):
    got = parse_assignment(text).value
    if value == "nan":
        assert got != got  # TOML's nan: refused later by the validation, which names the override
    else:
        assert got == value and type(got) is type(value)


@pytest.mark.parametrize("assignment, words", [
    ("bc[rm].force_N=1", ["--set bc[rm].force_N=1", "no [[bc]] named 'rm'", "ram"]),
    ("bc[5].h_W_m2K=1", ["bc has 2 entries", "no [5]"]),
    ("initial.velocity_m_s[2]=1", ["initial.velocity_m_s has 2 entries"]),
    ("material.young_Pa.x=1", ["material.young_Pa is a value"]),
    ("material[0]=1", ["material is not an array"]),
    ("bc.type=1", ["bc is an array"]),
    ("bc=1", ["array of tables"]),
    ("time=3", ["'time' is a section"]),
    ("a..b=1", ["is not a key path"]),
    ("a.b=", ["no value"]),
    ("a.b=[1, 2", ["is not a TOML value"]),
    ("noequals", ["PATH=VALUE"]),
    ("bc[ram].nothere.x=1", ["bc[ram].nothere is not in the case file"]),
    ("newsection[0].x=1", ["newsection is not in the case file"]),
])
def test_bad_paths_fail_naming_the_override(assignment, words):
    with pytest.raises(OverrideError) as err:
        _set(assignment)
    message = str(err.value)
    assert "\n" not in message
    for w in words:
        assert w in message, message


def test_override_forms():
    assert normalise_overrides(None) == []
    legacy = normalise_overrides({"time": {"end_s": 1.0}})
    assert legacy[0].path == "time" and apply_overrides({"time": {"end_s": 5.0, "dt_s": 1.0}}, legacy) == {
        "time": {"end_s": 1.0, "dt_s": 1.0}}  # a section's keys, merged (the reduced CI runs' form)
    import numpy as np

    ov = normalise_overrides({"initial.velocity_m_s": np.array([0.0, -1.0]), "a.b": (1, 2)})
    assert ov[0].value == [0.0, -1.0] and type(ov[0].value[0]) is float and ov[1].value == [1, 2]
    assert normalise_overrides(["a.b=1"])[0] == Override("a.b", 1, "--set a.b=1")
    for bad in (3, "a.b=1", [3], {1: 2}, {"a.b": None}, {"a.b": object()}):
        with pytest.raises(OverrideError):
            normalise_overrides(bad)


def test_paths_parse():
    assert parse_path("bc[ram].force_N.values[1]") == ["bc", "=ram", "force_N", "values", 1]
    assert parse_path('bc["my weld"].x') == ["bc", "=my weld", "x"]
    for bad in ("", " ", ".a", "a.", "a[", "a]", "a[b c]", "1a"):
        with pytest.raises(OverrideError):
            parse_path(bad)
