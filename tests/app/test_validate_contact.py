"""The contact section of make validate: its case edits and its report splice."""

from __future__ import annotations

from lmesim.app import validate_contact as vc
from lmesim.io.case import load_case


def test_contact_case_edits_the_contact_keys_only(tmp_path):
    path = vc._contact_case("taylor_bar_contact", {"contact": {"penalty_C_m": 1.0}}, tmp_path)
    bc = next(b for b in load_case(path).bcs if b["type"] == "contact_plane")
    assert bc["penalty_C_m"] == 1.0 and bc["method"] == "penalty"
    path = vc._contact_case("taylor_bar_contact", {"contact": {"method": "augmented_lagrangian",
                                                               "penetration_tol_m": 1e-9}}, tmp_path)
    bc = next(b for b in load_case(path).bcs if b["type"] == "contact_plane")
    assert bc["method"] == "augmented_lagrangian" and bc["penetration_tol_m"] == 1e-9 and bc["penalty_C_m"] == 10.0


def test_main_replaces_its_section_and_keeps_the_rest(tmp_path, monkeypatch):
    report = tmp_path / "validation.md"
    report.write_text(f"# Report\n\n## Before\n\ntext\n\n{vc.HEADING}\n\nold\n\n## After\n\nkept\n")
    monkeypatch.setattr(vc, "contact_section", lambda out, figdir: f"{vc.HEADING}\n\nnew\n")
    assert vc.main(["--out", str(tmp_path / "runs"), "--report", str(report)]) == 0
    text = report.read_text()
    assert "new" in text and "old" not in text and "## Before" in text and "## After\n\nkept" in text
