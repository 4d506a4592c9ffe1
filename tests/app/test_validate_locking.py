"""Sticking upsetting without volumetric locking (issue 16), reduced from the make validate section.

The shipped hot upsetting on its own 10 x 20 set, the full 3 mm stroke in 0.05 s steps, at 1 and
3 material points per triangle with the default ``volumetric = "nodal_patch"``: the end forces
agree (within 5 %, the section asks 3 % at 0.01 s steps) and lie in the slab band, and no point
outside the face-edge corners carries more than 3 x the average face pressure. The thesis's
``pointwise`` form fails the pressure check by far (on a 5 x 10 set, for time). Plus the
section's helpers: the corner mask, the slab band against the Johnson-Cook formula by hand, and
the report splice.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lmesim.app import validate_locking as vl
from lmesim.app.examples import examples_dir

REDUCED = {"time": {"end_s": 0.3, "dt_s": 0.05, "dt_max_s": 0.05}, "output": {"plots": False}}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("locking")
    found = {}
    for form, divisions, points in (("nodal_patch", (10, 20), 1), ("nodal_patch", (10, 20), 3),
                                    ("pointwise", (5, 10), 3)):
        run = vl.upsetting_run(out, divisions, points, form, extra=REDUCED)
        assert run.completed, run.summary.get("message")
        found[(form, points)] = run
    return found


@pytest.fixture(scope="module")
def band(runs):
    return vl.slab_band(examples_dir() / "hot_upsetting.toml", runs[("nodal_patch", 3)].mean_T_K)


def test_nodal_patch_forces_agree_across_point_counts(runs):
    """1 and 3 points per triangle within 5 % on this coarse, long-stepped set (kappa_s = 0.02 mu; it was 8.2 %
    apart at 0.1 mu, which stiffened the 3-point run)."""
    f1, f3 = runs[("nodal_patch", 1)].force_N, runs[("nodal_patch", 3)].force_N
    assert abs(f3 - f1) / min(f1, f3) < 0.05  # pointwise: 70 % on this set


def test_nodal_patch_forces_lie_in_the_slab_band(runs, band):
    assert runs[("nodal_patch", 3)].summary["metrics"]["platen_u_m:ram"] == pytest.approx(-0.003, rel=1e-9)
    for points in (1, 3):
        assert band.low_N <= runs[("nodal_patch", points)].force_N <= band.high_N  # 18.4-27.3 kN


def test_nodal_patch_pressure_stays_within_three_times_the_face_pressure_outside_the_corners(runs):
    for points in (1, 3):
        run = runs[("nodal_patch", points)]
        assert run.face_radius_m == pytest.approx(0.005, rel=1e-9)  # the face sticks
        assert run.p_avg_Pa > 200e6  # a pressed face (about 300 MPa)
        assert run.ratio_outside <= vl.PRESSURE_RATIO  # measured 2.4 and 2.6
        assert run.n_beyond == 0 and run.n_outside > 0.9 * run.final.weight.size


def test_the_pressure_check_fails_the_locked_pointwise_form(runs):
    locked = runs[("pointwise", 3)]
    assert locked.ratio_outside > 2 * vl.PRESSURE_RATIO  # measured 11
    assert locked.n_beyond > 0.1 * locked.n_outside


def test_corner_mask_takes_the_points_within_one_spacing_of_the_face_edges():
    ref = np.array([[5e-3, 0.0], [4.6e-3, 0.3e-3], [4.4e-3, 0.0], [5e-3, 10e-3], [5e-3, 9.5e-3], [5e-3, 5e-3],
                    [0.0, 0.0], [4.5e-3, 9.5e-3]])
    assert vl.corner_mask(ref, 5e-3, 10e-3, 0.5e-3).tolist() == [True, True, False, True, True, False, False,
                                                                  False]


def test_slab_band_is_the_formula_with_the_johnson_cook_flow_stress_by_hand():
    band = vl.slab_band(examples_dir() / "hot_upsetting.toml", 1110.0)
    p, rate = math.log(10 / 7), 0.010 / 0.007
    assert band.strain == pytest.approx(p, rel=1e-12) and band.rate_1_s == pytest.approx(rate, rel=1e-12)
    # high domain of Table 5.2 (the 600 C blend is 40 K wide: 1110 K is beyond it)
    t_star = (1110.0 - 873.15) / (1773.15 - 873.15)
    sigma0 = (125e6 + 200e6 * p**0.1) * (1 + 0.18 * math.log(rate / 0.05)) * (1 - t_star ** (1 / 2.778))
    assert band.sigma0_Pa == pytest.approx(sigma0, rel=1e-9)
    h, r0, r1 = 7e-3, 5e-3, 5e-3 * math.sqrt(10 / 7)
    assert band.low_N == pytest.approx(math.pi * r0**2 * sigma0 * (1 + 2 * r0 / (3 * math.sqrt(3) * h)), rel=1e-12)
    assert band.high_N == pytest.approx(math.pi * r1**2 * sigma0 * (1 + 2 * r1 / (3 * math.sqrt(3) * h)), rel=1e-12)


def test_splice_replaces_only_its_section_or_appends_it():
    text = f"# Report\n\n## Before\n\ntext\n\n{vl.HEADING}\n\nold\n\n## After\n\nkept\n"
    out = vl.splice(text, f"{vl.HEADING}\n\nnew\n")
    assert out == f"# Report\n\n## Before\n\ntext\n\n{vl.HEADING}\n\nnew\n\n## After\n\nkept\n"
    assert vl.splice("# Report\n", f"{vl.HEADING}\n\nnew\n") == f"# Report\n\n{vl.HEADING}\n\nnew\n"


def test_main_writes_its_section_into_the_report(tmp_path, monkeypatch):
    report = tmp_path / "validation.md"
    report.write_text(f"# Report\n\n{vl.HEADING}\n\nold\n\n## After\n\nkept\n")
    monkeypatch.setattr(vl, "locking_section", lambda out, figdir, reuse=False: f"{vl.HEADING}\n\nnew\n")
    assert vl.main(["--out", str(tmp_path / "runs"), "--report", str(report)]) == 0
    text = report.read_text()
    assert "new" in text and "old" not in text and "## After\n\nkept" in text


def test_corner_zone_adds_the_corner_points_patches():
    from lmesim.physics.volumetric import seed_patches

    radius, height, spacing = 5e-3, 10e-3, 0.5e-3
    r, z = np.meshgrid(np.linspace(0, radius, 11), np.linspace(0, height, 21))
    nodes = np.column_stack([r.ravel(), z.ravel()])
    rng = np.random.default_rng(1)
    points = np.column_stack([rng.uniform(0, radius, 4000), rng.uniform(0, height, 4000)])
    zone = vl.corner_patch_mask(points, nodes, radius, height, spacing)
    near = vl.corner_mask(points, radius, height, spacing)
    _, patch = seed_patches(points, nodes)
    assert np.all(zone[near])  # the one-spacing points are in it
    assert zone.sum() > near.sum()  # and the rest of their patches
    assert set(np.unique(patch[zone])) == set(np.unique(patch[near]))  # whole patches, no others
    d = vl.corner_distance(points, radius, height) / spacing
    assert d[zone].max() < 3.0 and not zone[d > 3.0].any()  # 2.5-spacing seeds: patches reach ~2 spacings
