"""docs/case-keys.md is generated from the analyses' declarations and must be current."""

from pathlib import Path

from lmesim.app.keydocs import render


def test_committed_key_reference_is_current():
    committed = (Path(__file__).resolve().parents[2] / "docs" / "case-keys.md").read_text()
    assert committed == render(), "regenerate: python -m lmesim.app.keydocs docs/case-keys.md"
