"""The RFW section of the validation report: its case variants check, and its verdicts follow the numbers."""

from __future__ import annotations

from lmesim.app import validate_rfw
from lmesim.app.runner import check_case


def test_penalty_variants_are_valid_cases(tmp_path):
    for c in validate_rfw.PENALTIES:
        text = validate_rfw._case_text(c)
        assert f"penalty_C_m = {c}" in text and 'method = "penalty"' in text
        path = tmp_path / f"C{c:g}.toml"
        path.write_text(text)
        check_case(path)


def _figures(upset: float, peak: float) -> dict:
    return {"status": "completed", "steps": 100, "wall_s": 60.0, "nodes": 297, "upset_mm": upset,
            "upset_friction_mm": 1.0, "peak_K": peak, "penetration_um": 0.01, "flash_inner_mm": 1.0,
            "flash_outer_mm": 2.0, "haz_mid_mm": 8.0, "t85_s": (50.0, 60.0), "energy": 0.01, "end_s": 300.0,
            "torque_peak": 150.0, "torque_end_friction": 70.0}


def test_the_density_verdict_follows_the_two_finest_runs(tmp_path, monkeypatch):
    finest = {"upset": 2.5}

    def fake(out, name, divisions, penalty_C_m=None):
        if divisions == validate_rfw.DENSITIES[2] and penalty_C_m is None:
            return _figures(finest["upset"], 1750.0)
        return _figures(2.4, 1745.0)

    monkeypatch.setattr(validate_rfw, "weld_run", fake)
    text = validate_rfw.rfw_section(tmp_path)
    assert "changes by 4.2 %" in text and "(the issue asks for less than 5 %: met)" in text
    finest["upset"] = 2.6
    assert "NOT met" in validate_rfw.rfw_section(tmp_path)


def test_a_weld_is_read_back_only_while_its_case_and_the_sources_are_unchanged(tmp_path):
    """The stale-result hazard of this stop: the heat-capacity fix changed the code, not the case text."""
    import json

    from lmesim.app.report import source_digest

    case, sources, summary = tmp_path / "w.toml", tmp_path / "w.sources", tmp_path / "w" / "summary.json"
    summary.parent.mkdir()
    case.write_text("text")
    summary.write_text(json.dumps({"status": "completed"}))
    digest = source_digest()
    assert len(digest) == 64 and digest == source_digest()
    assert not validate_rfw.reusable(case, "text", sources, digest, summary)  # no digest: computed by unknown code
    sources.write_text(digest)
    assert validate_rfw.reusable(case, "text", sources, digest, summary)
    assert not validate_rfw.reusable(case, "other text", sources, digest, summary)
    assert not validate_rfw.reusable(case, "text", sources, "0" * 64, summary)
    summary.write_text(json.dumps({"status": "failed"}))
    assert not validate_rfw.reusable(case, "text", sources, digest, summary)
