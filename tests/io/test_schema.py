"""The case-file schema (lmesim.core.schema): defaults, unknown keys, types, finiteness, checks, labels."""

from __future__ import annotations

import math

import pytest

from lmesim.core.errors import CaseError, InputError
from lmesim.core.schema import REQUIRED, Key, at_least, in_range, label, non_negative, one_of, positive, validate_table

SPEC = {
    "end_s": Key(float, REQUIRED, "end time, s", positive),
    "dt_s": Key(float, 1.0, "time step, s", positive),
    "steps": Key(int, 10, "number of steps", at_least(1)),
    "plots": Key(bool, True, "write plots"),
    "mode": Key(str, "a", "a | b", one_of("a", "b")),
    "size_m": Key(list, None, "edge lengths, m", positive),
    "value_K": Key((float, dict), 300.0, "temperature, K (number or table)", positive),
    "name": Key(str, REQUIRED, "a name", label),
    "offset_m": Key(float, 0.0, "offset, m"),
}


def _v(table, spec=SPEC, **kw):
    return validate_table(table, spec, "[sec]", "case.toml", **kw)


def _err(table, spec=SPEC, **kw) -> str:
    with pytest.raises(CaseError) as info:
        _v(table, spec, **kw)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("case.toml: ")
    return msg


# -- defaults and conversion ----------------------------------------------------------------
def test_defaults_are_filled_in_and_the_input_is_not_changed():
    table = {"end_s": 5, "name": "x"}
    out = _v(table)
    assert out == {"end_s": 5.0, "dt_s": 1.0, "steps": 10, "plots": True, "mode": "a", "size_m": None,
                   "value_K": 300.0, "name": "x", "offset_m": 0.0}
    assert table == {"end_s": 5, "name": "x"}
    assert isinstance(out["end_s"], float)  # an integer is accepted for a number and becomes a float


def test_given_values_are_kept():
    out = _v({"end_s": 2.5, "name": "n", "steps": 3, "plots": False, "mode": "b", "size_m": [1, 2.0],
              "value_K": {"times_s": [0.0, 1.0], "values": [300.0, 400.0]}})
    assert out["steps"] == 3 and out["plots"] is False and out["mode"] == "b" and out["size_m"] == [1, 2.0]
    assert out["value_K"] == {"times_s": [0.0, 1.0], "values": [300.0, 400.0]}


def test_missing_required_key_names_it_and_its_doc():
    assert "missing key 'end_s' in [sec] (end time, s)" in _err({"name": "x"})


def test_not_a_table():
    assert "[sec] must be a table" in _err([1, 2])


# -- unknown keys ---------------------------------------------------------------------------
def test_unknown_key_with_did_you_mean():
    msg = _err({"end_s": 1.0, "name": "x", "end_time_s": 2.0})
    assert "unknown key 'end_time_s' in [sec]" in msg and "did you mean 'end_s'?" in msg


def test_wrong_unit_suggests_the_si_key():
    msg = _err({"end_s": 1.0, "name": "x", "value_C": 20.0})
    assert "unknown key 'value_C'" in msg and "did you mean 'value_K'?" in msg and "SI" in msg


def test_unknown_key_without_a_close_match_lists_the_allowed_keys():
    msg = _err({"end_s": 1.0, "name": "x", "zzz": 1})
    assert "unknown key 'zzz'" in msg and "allowed: dt_s, end_s, mode" in msg


def test_key_of_another_section_says_why():
    msg = _err({"end_s": 1.0, "name": "x", "young_Pa": 1.0}, not_here={"young_Pa": "it belongs to elastic"})
    assert "[sec] young_Pa does not apply here: it belongs to elastic" in msg


# -- types ------------------------------------------------------------------------------------
@pytest.mark.parametrize("key, value, expected", [
    ("end_s", "1.0", "must be a number"),
    ("end_s", [1.0], "must be a number"),
    ("end_s", True, "must be a number"),  # a bool is not a number
    ("end_s", {"times_s": [0.0], "values": [1.0]}, "must be a number"),
    ("steps", 2.0, "must be an integer"),
    ("steps", True, "must be an integer"),
    ("steps", "3", "must be an integer"),
    ("plots", 1, "must be true/false"),
    ("plots", "yes", "must be true/false"),
    ("mode", 1, "must be a string"),
    ("size_m", 1.0, "must be a list"),
    ("size_m", "1, 2", "must be a list"),
    ("value_K", [300.0, 400.0], "must be a number or a table"),
    ("value_K", "hot", "must be a number or a table"),
    ("name", 3, "must be a string"),
])
def test_type_errors_name_the_key_and_the_expected_type(key, value, expected):
    table = {"end_s": 1.0, "name": "x", key: value}
    msg = _err(table)
    assert f"[sec] {key} = {value!r} {expected}" in msg


# -- finiteness and size --------------------------------------------------------------------
@pytest.mark.parametrize("key, value", [
    ("end_s", math.inf), ("end_s", -math.inf), ("end_s", math.nan), ("offset_m", math.nan),
    ("size_m", [1.0, math.inf]), ("size_m", [[1.0], [math.nan]]),
    ("value_K", {"times_s": [0.0, 1.0], "values": [300.0, math.nan]}),
    ("value_K", {"times_s": [0.0, math.inf], "values": [300.0, 400.0]}),
])
def test_nan_and_inf_are_refused_everywhere(key, value):
    msg = _err({"end_s": 1.0, "name": "x", key: value})
    assert f"[sec] {key} = " in msg and "must be finite" in msg


@pytest.mark.parametrize("key, value", [
    ("steps", 2**63), ("end_s", 10**400), ("offset_m", -(10**30)), ("size_m", [1, 10**20]),
    ("value_K", {"times_s": [0, 10**400], "values": [300, 400]}),
])
def test_integers_beyond_64_bits_are_refused(key, value):
    msg = _err({"end_s": 1.0, "name": "x", key: value})
    assert f"[sec] {key}: an integer is too large" in msg
    assert len(msg) < 300  # the value itself is not printed


def test_largest_64_bit_integer_is_accepted():
    assert _v({"end_s": 1.0, "name": "x", "steps": 2**63 - 1})["steps"] == 2**63 - 1


# -- checks ---------------------------------------------------------------------------------
@pytest.mark.parametrize("key, value, expected", [
    ("end_s", 0.0, "must be > 0"),
    ("end_s", -1, "must be > 0"),
    ("dt_s", -1e-3, "must be > 0"),
    ("steps", 0, "must be >= 1"),
    ("mode", "c", "must be one of a, b"),
    ("size_m", [1.0, 0.0], "must be > 0"),
    ("size_m", [1.0, -2.0], "must be > 0"),
])
def test_checks_name_the_key_and_the_value(key, value, expected):
    msg = _err({"end_s": 1.0, "name": "x", key: value})
    assert f"[sec] {key} = " in msg and expected in msg


@pytest.mark.parametrize("values", [[300.0, -5.0], [0.0, 300.0], [-1, -2]])
def test_positive_check_applies_to_time_table_values(values):
    msg = _err({"end_s": 1.0, "name": "x", "value_K": {"times_s": [0.0, 1.0], "values": values}})
    assert "value_K = " in msg and "must be > 0" in msg


def test_positive_check_does_not_apply_to_time_table_times():
    """times_s may start at 0 (a positive temperature table starting at t = 0 is fine)."""
    out = _v({"end_s": 1.0, "name": "x", "value_K": {"times_s": [0.0, 1.0], "values": [300.0, 400.0]}})
    assert out["value_K"]["times_s"] == [0.0, 1.0]


def test_malformed_time_tables_are_left_to_the_time_function_check():
    """Strings or a missing ``values`` in a table are not reported as 'must be > 0' (the shape is
    checked where the table becomes a TimeFunction)."""
    _v({"end_s": 1.0, "name": "x", "value_K": {"times_s": [0.0], "values": ["a"]}})
    _v({"end_s": 1.0, "name": "x", "value_K": {"times_s": [0.0]}})


def test_check_helpers_directly():
    assert positive(1.0) is None and positive(0.0) and positive([1, 0])
    assert non_negative(0.0) is None and non_negative(-1e-300)
    assert at_least(1.0)(1.0) is None and "must be >= 1" in at_least(1.0)(0.5)
    assert in_range(0.0, 1.0)(0.5) is None and in_range(0.0, 1.0)(1.0) and in_range(0.0, 1.0, closed=True)(1.0) is None
    assert "must be in (0.0, 1.0)" in in_range(0.0, 1.0)(0.0)
    assert one_of("a", "b")("b") is None and one_of("a", "b")("c") == "must be one of a, b"
    assert positive("text") is None  # a wrong type is the type check's to report


# -- labels ---------------------------------------------------------------------------------
@pytest.mark.parametrize("value, expected", [
    ("", "is empty"),
    ("   ", "is empty"),
    ("a,b", "without commas, colons or quotes"),
    ("a:b", "without commas, colons or quotes"),
    ('a"b', "without commas, colons or quotes"),
    ("tab\there", "printable"),
    ("line\nbreak", "printable"),
    ("x" * 81, "at most 80 characters"),
])
def test_label_checks(value, expected):
    assert expected in _err({"end_s": 1.0, "name": value})


@pytest.mark.parametrize("value", ["mid", "x050", "probe 1", "T-hot_2", "Ü" * 80])
def test_good_labels(value):
    assert _v({"end_s": 1.0, "name": value})["name"] == value


def test_label_of_an_optional_key_may_be_empty_only_by_its_check():
    spec = {"name": Key(str, "", "optional name", label)}
    assert "must not be empty" in _err({"name": " "}, spec)
    assert _v({}, spec) == {"name": ""}


def test_case_error_is_an_input_error():
    with pytest.raises(InputError):
        _v({"name": "x"})
