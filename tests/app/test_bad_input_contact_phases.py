"""Bad input for the keys of issue 15 (contact_plane, [[phase]], [[bc]] phases, platen "hold").

Each is refused by ``lmesim check`` with exit code 2 and one line on stderr naming the file
and the offending key, before anything is computed.
"""

from __future__ import annotations

import pytest

from lmesim.app.cli import main

BASE = """
[case]
name = "bad"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = 0.005
length_m = 0.01
divisions = [3, 4]
points_per_simplex = 1

[material]
preset = "P265GH_table_4_3"

[time]
end_s = 2.0
dt_s = 0.1

[[phase]]
name = "press"
end_s = {phase1}

[[phase]]
name = "hold"
end_s = {phase2}

[[bc]]
type = "contact_plane"
name = "anvil"
region = "z_min"
point_m = {point}
normal = {normal}
{contact_extra}

[[bc]]
type = "rigid_platen"
region = "z_max"
name = "ram"
component = "z"
force_N = -1000.0
phases = {phases}

[[bc]]
type = "rigid_platen"
region = "z_max"
name = "ram"
component = "z"
displacement_m = {hold}
phases = ["hold"]
"""

GOOD = dict(phase1="1.0", phase2="2.0", point="[0.0, 0.0]", normal="[0.0, 1.0]", contact_extra="",
            phases='["press"]', hold='"hold"')

BAD = [
    ("plane misses", dict(point="[0.0, -1.0]"), "misses the body"),
    ("body inside plane", dict(point="[0.0, 0.005]"), "inside the rigid plane"),
    ("normal zero", dict(normal="[0.0, 0.0]"), "normal"),
    ("normal tilted axisym", dict(normal="[1.0, 1.0]"), "normal"),
    ("normal nan", dict(normal="[0.0, nan]"), "normal"),
    ("point wrong length", dict(point="[0.0]"), "point_m"),
    ("point string", dict(point='"origin"'), "point_m"),
    ("negative C", dict(contact_extra="penalty_C_m = -1.0"), "penalty_C_m"),
    ("nan C", dict(contact_extra="penalty_C_m = nan"), "penalty_C_m"),
    ("inf C", dict(contact_extra="penalty_C_m = inf"), "penalty_C_m"),
    ("C wrong type", dict(contact_extra='penalty_C_m = "ten"'), "penalty_C_m"),
    ("negative stiffness", dict(contact_extra="penalty = \"surface\"\nstiffness_Pa_m = -1e12"), "stiffness_Pa_m"),
    ("negative tol", dict(contact_extra="penetration_tol_m = -1e-9"), "penetration_tol_m"),
    ("zero updates", dict(contact_extra="max_updates = 0"), "max_updates"),
    ("unknown method", dict(contact_extra='method = "lagrange"'), "method"),
    ("unknown penalty", dict(contact_extra='penalty = "volume"'), "penalty"),
    ("contact phases", dict(contact_extra='phases = ["press"]'), "phases"),
    ("phase times not increasing", dict(phase1="2.0", phase2="1.0"), "must exceed"),
    ("phase ends after end_s", dict(phase2="3.0"), "after [time] end_s"),
    ("last phase before end_s", dict(phase2="1.5"), "before [time] end_s"),
    ("phase negative", dict(phase1="-1.0"), "end_s"),
    ("phase nan", dict(phase1="nan"), "end_s"),
    ("unknown phase name", dict(phases='["pres"]'), "no [[phase]] named 'pres'"),
    ("empty phases", dict(phases="[]"), "phases"),
    ("phases not strings", dict(phases="[1]"), "phases"),
    ("hold misspelt", dict(hold='"holdd"'), "displacement_m"),
    ("phase named twice", dict(phases='["press", "press"]'), "names a phase twice"),
    ("platen twice in a phase", dict(phases='["press", "hold"]'), "two conditions acting in [[phase]] 'hold'"),
    ("C with the surface form", dict(contact_extra='penalty = "surface"\npenalty_C_m = 5.0'), "penalty_C_m"),
    ("stiffness with the nodal form", dict(contact_extra="stiffness_Pa_m = 1e12"), "stiffness_Pa_m"),
    ("tolerance with a penalty", dict(contact_extra='method = "penalty"\npenetration_tol_m = 1e-9'),
     "penetration_tol_m"),
    ("contact on fixed dofs", dict(contact_extra='[[bc]]\ntype = "displacement"\nregion = "z_min"\nz_m = 0.0'),
     "prescribes"),
]


def _write(tmp_path, **changes):
    values = dict(GOOD, **changes)
    path = tmp_path / "case.toml"
    path.write_text(BASE.format(**values))
    return path


def test_the_good_case_checks(tmp_path, capsys):
    assert main(["check", str(_write(tmp_path))]) == 0


@pytest.mark.parametrize(("what", "changes", "needle"), BAD, ids=[b[0] for b in BAD])
def test_bad_value_is_one_line_naming_the_key(tmp_path, capsys, what, changes, needle):
    path = _write(tmp_path, **changes)
    code = main(["check", str(path)])
    err = capsys.readouterr().err.strip()
    assert code == 2, (what, err)
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    assert str(path) in err and needle in err, err
