"""material_point [time] sub-stepping keys (dt_min_s, cut, growth): defaults, runs, bad values."""

import json

import pytest

from lmesim.app.cli import main
from lmesim.app.runner import check_analysis, check_case, run_case
from lmesim.io.case import CaseError

from .test_material_point import write

BAD = [
    ("dt_min_s = 0.0", "dt_min_s", "> 0"),
    ("dt_min_s = -1.0e-6", "dt_min_s", "> 0"),
    ("dt_min_s = nan", "dt_min_s", "finite"),
    ("dt_min_s = inf", "dt_min_s", "finite"),
    ('dt_min_s = "1e-6"', "dt_min_s", "must be a number"),
    ("dt_min_s = true", "dt_min_s", "must be a number"),
    ("dt_min_s = 2.0e-3", "dt_min_s", "exceeds dt_s"),
    ("cut = 0.0", "cut", "(0.0, 1.0)"),
    ("cut = 1.0", "cut", "(0.0, 1.0)"),
    ("cut = -0.5", "cut", "(0.0, 1.0)"),
    ("cut = nan", "cut", "finite"),
    ('cut = "half"', "cut", "must be a number"),
    ("growth = 1.0", "growth", "must exceed 1"),
    ("growth = 0.0", "growth", "must exceed 1"),
    ("growth = -2.0", "growth", "must exceed 1"),
    ("growth = inf", "growth", "finite"),
    ("growth = [1.5]", "growth", "must be a number"),
]


@pytest.mark.parametrize("line, key, needle", BAD, ids=[b[0] for b in BAD])
def test_bad_sub_stepping_keys_are_refused_with_one_line(tmp_path, capsys, line, key, needle):
    path = write(tmp_path)
    path.write_text(path.read_text().replace("dt_s = 1.0e-3\n", f"dt_s = 1.0e-3\n{line}\n"))
    with pytest.raises(CaseError) as info:
        check_case(path)
    message = str(info.value)
    assert "\n" not in message and key in message and needle in message, message
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert key in err and "Traceback" not in err


def test_defaults_and_given_keys_reach_the_driver(tmp_path):
    control = check_analysis(write(tmp_path)).control
    assert (control.dt_min_s, control.cut, control.growth) == (None, 0.5, 1.5)
    assert control.smallest(1e-3) == pytest.approx(1e-3 / 1024)
    path = write(tmp_path)
    path.write_text(path.read_text().replace("dt_s = 1.0e-3\n", "dt_s = 1.0e-3\ndt_min_s = 1.0e-5\ncut = 0.25\n"
                                                                 "growth = 2\n"))
    control = check_analysis(path).control
    assert (control.dt_min_s, control.cut, control.growth) == (1e-5, 0.25, 2.0)
    summary = run_case(path, tmp_path / "out", progress=False)
    assert summary["status"] == "completed"
    assert summary["sub_steps"] == {"mp": 50} and summary["step_cuts"] == {"mp": 0}
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["step_cuts"] == {"mp": 0}
