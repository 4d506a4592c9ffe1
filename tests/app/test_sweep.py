"""``lmesim sweep`` on a Dask LocalCluster: the Taylor bar over impact velocity (reduced node set), each
variant equal to the same case run alone, a second start that skips what is done, and the records and
tables of the sweep."""

import csv
import json
import math
from pathlib import Path

import pytest

import lmesim
from lmesim.app.cli import main
from lmesim.app.examples import examples_dir
from lmesim.app.runner import run_case

TAYLOR = examples_dir() / "taylor_bar.toml"
#: a Taylor bar of 42 steps on 2 x 10 divisions, no plots (a few seconds a variant)
REDUCED = ["geometry.divisions=[2, 10]", "time.end_s=10e-6", "output.plots=false"]
VELOCITIES = [-150.0, -200.0, -250.0]


def write_sweep(folder: Path, body: str = "", **sweep: object) -> Path:
    """A sweep file of the reduced Taylor bar over the impact velocity (``sweep`` keys replace [sweep]'s)."""
    keys = {"name": '"taylor_v"', "case": json.dumps(str(TAYLOR)), "set": json.dumps(REDUCED),
            "metrics": '["final_length_mm", "mushroom_radius_mm", "max_eq_plastic_strain"]',
            "constraints": '["max_eq_plastic_strain < 0.7"]'}
    keys.update({k: str(v) for k, v in sweep.items()})
    text = "[sweep]\n" + "".join(f"{k} = {v}\n" for k, v in keys.items())
    text += body or ("[[parameter]]\nname = \"impact_velocity_m_s\"\nkey = \"initial.velocity_m_s[1]\"\n"
                     f"values = {json.dumps(VELOCITIES)}\nunit = \"m/s\"\n")
    path = folder / "sweep.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def taylor_sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep")
    path = write_sweep(root)
    records = lmesim.sweep(path, root / "out", progress=False)
    return {"path": path, "out": root / "out", "records": records}


def test_every_variant_completes_with_its_velocity(taylor_sweep):
    records, out = taylor_sweep["records"], taylor_sweep["out"]
    assert records.status == "completed"
    assert [r["status"] for r in records] == ["completed"] * 3
    assert [r["impact_velocity_m_s"] for r in records] == VELOCITIES
    for r in records:
        summary = json.loads((out / r["run_dir"] / "summary.json").read_text())
        assert summary["overrides"]["initial.velocity_m_s[1]"] == r["impact_velocity_m_s"]
        assert summary["overrides"]["geometry.divisions"] == [2, 10]
        assert summary["metrics"]["final_length_mm"] == r["final_length_mm"]
    lengths = [r["final_length_mm"] for r in records]
    assert lengths[0] > lengths[1] > lengths[2]  # a faster impact shortens the bar more
    strains = [r["max_eq_plastic_strain"] for r in records]
    assert [r["acceptable"] for r in records] == [s < 0.7 for s in strains]
    assert any(r["acceptable"] for r in records) and not all(r["acceptable"] for r in records), strains


def test_a_variant_equals_the_same_case_run_alone(taylor_sweep, tmp_path):
    out = taylor_sweep["out"]
    variant = out / "variants" / "v002"
    alone = run_case(variant / "case.toml", tmp_path / "alone", progress=False)  # as lmesim run would
    swept = json.loads((variant / "summary.json").read_text())
    assert alone["case_hash"] == swept["case_hash"]
    assert set(alone["metrics"]) == set(swept["metrics"])
    for name, value in swept["metrics"].items():  # the kernels are deterministic: bit for bit
        assert alone["metrics"][name] == value or math.isclose(alone["metrics"][name], value, rel_tol=1e-10), name


def test_tables_and_records(taylor_sweep):
    out, records = taylor_sweep["out"], taylor_sweep["records"]
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [r["variant"] for r in rows] == ["v001", "v002", "v003"]
    assert list(rows[0])[:3] == ["variant", "impact_velocity_m_s", "status"]
    assert float(rows[1]["final_length_mm"]) == records[1]["final_length_mm"]
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["status"] == "completed" and doc["counts"] == {"completed": 3}
    assert doc["parameters"][0]["keys"] == ["initial.velocity_m_s[1]"]
    assert doc["acceptable"] == sum(1 for r in records if r["acceptable"])
    assert (out / "sweep.toml").read_text() == taylor_sweep["path"].read_text()
    frame = records.to_frame()
    assert list(frame["variant"]) == ["v001", "v002", "v003"]


def test_a_second_start_skips_the_completed_variants(taylor_sweep):
    again = lmesim.sweep(taylor_sweep["path"], taylor_sweep["out"], progress=False)
    assert [r["reused"] for r in again] == [True] * 3
    assert [r["final_length_mm"] for r in again] == [r["final_length_mm"] for r in taylor_sweep["records"]]


def test_a_changed_value_reruns_only_the_variants_it_changes(taylor_sweep, tmp_path):
    path = write_sweep(tmp_path, body="[[parameter]]\nname = \"impact_velocity_m_s\"\n"
                       "key = \"initial.velocity_m_s[1]\"\nvalues = [-150.0, -210.0, -250.0]\n")
    records = lmesim.sweep(path, taylor_sweep["out"], progress=False)
    assert [r["reused"] for r in records] == [True, False, True]
    assert records[1]["impact_velocity_m_s"] == -210.0 and records[1]["status"] == "completed"


def test_dry_run_lists_and_writes_nothing(tmp_path, capsys):
    path = write_sweep(tmp_path)
    assert main(["sweep", str(path), "--dry-run", "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "3 variants" in out and "v003  impact_velocity_m_s = -250" in out
    assert not (tmp_path / "out").exists()


def test_the_validation_section_tables_and_compares_a_variant(taylor_sweep, tmp_path):
    from lmesim.app.validate_sweep import _alone, _table

    records = lmesim.sweep(taylor_sweep["path"], taylor_sweep["out"], progress=False)  # read back
    table = _table(records, ["final_length_mm"])
    assert len(table) == 2 + 3 and table[2].startswith("| v001 | -150 | completed |")
    assert "equal bit for bit" in _alone(records, "v001", tmp_path)


def test_a_variant_of_another_lmesim_version_is_rerun(taylor_sweep):
    summary_path = taylor_sweep["out"] / "variants" / "v003" / "summary.json"
    summary = json.loads(summary_path.read_text())
    summary_path.write_text(json.dumps(summary | {"lmesim_version": "0.0.1"}))
    again = lmesim.sweep(taylor_sweep["path"], taylor_sweep["out"], progress=False,
                         overrides={"output.plots": False})  # the dict form; the same value as [sweep] set
    assert [r["reused"] for r in again] == [True, True, False]
    assert json.loads(summary_path.read_text())["lmesim_version"] == lmesim.__version__


def test_the_copy_of_the_sweep_file_reruns_from_anywhere(taylor_sweep, tmp_path, capsys):
    copy = taylor_sweep["out"] / "sweep.toml"
    assert str(TAYLOR) in copy.read_text()  # the case path made absolute
    assert main(["sweep", str(copy), "--dry-run"]) == 0
    assert "3 variants" in capsys.readouterr().out


def test_a_plot_not_drawn_again_is_removed(taylor_sweep):
    plots = taylor_sweep["out"] / "plots"
    stale = plots / "window_old_metric.png"
    stale.write_bytes(b"old")
    mine = plots / "notes.txt"
    mine.write_text("keep")
    lmesim.sweep(taylor_sweep["path"], taylor_sweep["out"], progress=False)
    assert not stale.exists() and mine.read_text() == "keep"
    assert (plots / "metrics_vs_impact_velocity_m_s.png").is_file()


def test_an_integer_and_a_float_give_one_case_hash():
    from lmesim.app.runner import check_case
    from lmesim.io.checkpoint import case_hash

    assert case_hash(check_case(TAYLOR, ["initial.velocity_m_s[1]=-175"])) == \
        case_hash(check_case(TAYLOR, ["initial.velocity_m_s[1]=-175.0"]))
    assert case_hash(check_case(TAYLOR, ["initial.velocity_m_s[1]=-175"])) != \
        case_hash(check_case(TAYLOR, ["initial.velocity_m_s[1]=-175.5"]))
