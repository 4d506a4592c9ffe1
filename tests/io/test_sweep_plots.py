"""A sweep's plots: which files each kind of sweep writes, and the grid tables behind the window maps."""

import itertools

import numpy as np
import pytest
from matplotlib.image import imread

from lmesim.io.sweep_plots import acceptable_outline, file_stem, grid_table, render_sweep_plots

RPM = [800.0, 1000.0, 1200.0]
FORCE = [2.0, 4.0, 6.0]
LIMIT = {"metric": "m_mm:mid", "op": ">", "bound": 1030.0, "text": "m_mm:mid > 1030"}


def _params(xs=RPM, ys=FORCE):
    return [{"name": "rotation_rpm", "unit": "rpm", "values": list(xs)},
            {"name": "force_kN", "unit": "kN", "values": list(ys)}]


def _grid(xs=RPM, ys=FORCE, bound=LIMIT["bound"], failed=()):
    """Records of the product grid in itertools.product order, m = x + 10 y, acceptable where m > bound."""
    records = []
    for k, (x, y) in enumerate(itertools.product(xs, ys)):
        m = x + 10.0 * y
        ok = k not in failed
        records.append({"variant": f"v{k + 1:03d}", "rotation_rpm": x, "force_kN": y,
                        "status": "completed" if ok else "failed", "wall_time_s": 1.5, "steps": 10,
                        "m_mm:mid": m if ok else None, "n_K": 2.0 * m if ok else None,
                        "acceptable": (m > bound) if ok else None})
    return records


def _check_pngs(paths, folder):
    assert sorted(paths) == sorted(folder.glob("*.png"))
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        image = imread(path)
        assert image.shape[0] > 0 and image.shape[1] > 0
    return {p.name for p in paths}


def test_file_stem_replaces_odd_characters():
    assert file_stem("haz_width_mm:mid") == "haz_width_mm_mid"
    assert file_stem("a b/c-1.5") == "a_b_c-1.5"


def test_grid_table_puts_each_value_in_its_cell():
    xs, ys = [1.0, 2.0, 3.0], [10.0, 20.0]  # not square: a transposed table has the wrong shape
    table = grid_table(_params(xs, ys), _grid(xs, ys), "m_mm:mid")
    assert table.shape == (2, 3)
    np.testing.assert_allclose(table, np.array(xs)[None, :] + 10.0 * np.array(ys)[:, None])
    shuffled = _grid(xs, ys)[::-1]  # found by value, not by position
    np.testing.assert_allclose(grid_table(_params(xs, ys), shuffled, "m_mm:mid"), table)


def test_grid_table_leaves_variants_that_did_not_complete_missing():
    records = _grid(failed={1, 5})
    records[5]["m_mm:mid"] = 0.0  # a stale number of a failed variant is not drawn
    table = grid_table(_params(), records, "m_mm:mid")
    assert np.isnan(table[1, 0]) and np.isnan(table[2, 1])  # v002 = (800, 4), v006 = (1000, 6)
    assert np.isfinite(table).sum() == 7


def test_acceptable_cells_and_their_outline():
    accepted = grid_table(_params(), _grid(), "acceptable")
    expected = np.array([[0, 0, 1],   # force 2 kN: m = 820, 1020, 1220
                         [0, 1, 1],   # force 4 kN: m = 840, 1040, 1240
                         [0, 1, 1]])  # force 6 kN: m = 860, 1060, 1260; acceptable: m > 1030
    np.testing.assert_array_equal(accepted, expected)
    edges = np.arange(4.0)
    segments = {tuple(s) for s in acceptable_outline(accepted == 1.0, edges, edges)}
    assert len(segments) == 10  # five cells, five shared sides: 20 - 2 * 5
    assert ((1.0, 1.0), (1.0, 2.0)) in segments  # the left side of (1000, 4)
    assert ((2.0, 1.0), (2.0, 2.0)) not in segments  # between (1000, 4) and (1200, 4), both acceptable
    assert ((2.0, 0.0), (3.0, 0.0)) in segments  # the grid's lower edge under (1200, 2)


def test_two_parameter_grid_writes_curves_maps_and_the_window(tmp_path):
    paths = render_sweep_plots(_params(), _grid(), ["m_mm:mid", "n_K"], [LIMIT], "grid", tmp_path)
    assert _check_pngs(paths, tmp_path) == {"metrics_vs_rotation_rpm.png", "metrics_vs_force_kN.png",
                                            "window_m_mm_mid.png", "window_n_K.png", "process_window.png"}


def test_without_constraints_there_is_no_process_window_and_metrics_default_to_the_numbers(tmp_path):
    records = _grid()
    for r in records:
        r["acceptable"] = None
        r["message"] = "ok"
    paths = render_sweep_plots(_params(), records, [], [], "grid", tmp_path)
    assert _check_pngs(paths, tmp_path) == {"metrics_vs_rotation_rpm.png", "metrics_vs_force_kN.png",
                                            "window_m_mm_mid.png", "window_n_K.png"}


def test_one_parameter_writes_only_its_curves(tmp_path):
    values = [1.0, 2.0, 3.0, 4.0, 5.0]
    records = [{"variant": f"v{k + 1:03d}", "speed_m_s": v, "status": "completed", "upset_mm": v ** 2,
                "acceptable": v ** 2 > 5.0} for k, v in enumerate(values)]
    constraint = {"metric": "upset_mm", "op": ">", "bound": 5.0, "text": "upset_mm > 5"}
    paths = render_sweep_plots([{"name": "speed_m_s", "unit": "", "values": values}], records, ["upset_mm"],
                               [constraint], "grid", tmp_path)
    assert _check_pngs(paths, tmp_path) == {"metrics_vs_speed_m_s.png"}


def test_failed_variants_and_an_empty_metric_are_skipped(tmp_path):
    records = _grid(failed={0, 4, 8})
    for r in records:
        r["empty_mm"] = None
    paths = render_sweep_plots(_params(), records, ["m_mm:mid", "empty_mm"], [LIMIT], "grid", tmp_path)
    assert _check_pngs(paths, tmp_path) == {"metrics_vs_rotation_rpm.png", "metrics_vs_force_kN.png",
                                            "window_m_mm_mid.png", "process_window.png"}


def test_all_variants_failed_writes_nothing(tmp_path):
    paths = render_sweep_plots(_params(), _grid(failed=set(range(9))), ["m_mm:mid"], [LIMIT], "grid", tmp_path)
    assert paths == [] and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("combine, params, expected", [
    ("list", 2, {"metrics_vs_rotation_rpm.png", "metrics_vs_force_kN.png"}),
    ("grid", 3, {"metrics_vs_rotation_rpm.png", "metrics_vs_force_kN.png", "metrics_vs_material.png"}),
])
def test_lists_and_larger_grids_write_only_curves(tmp_path, combine, params, expected):
    parameters = _params()
    records = _grid() if combine == "grid" else [r for k, r in enumerate(_grid()) if k in (0, 4, 8)]
    if params == 3:  # a parameter of text values
        parameters.append({"name": "material", "unit": "", "values": ["steel", "Ti-6Al-4V"]})
        records = [dict(r, material=m, variant=f"{r['variant']}{m[0]}") for r in records
                   for m in ("steel", "Ti-6Al-4V")]
    paths = render_sweep_plots(parameters, records, ["m_mm:mid"], [LIMIT], combine, tmp_path)
    assert _check_pngs(paths, tmp_path) == expected


def test_a_single_variant_grid(tmp_path):
    paths = render_sweep_plots(_params([1000.0], [4.0]), _grid([1000.0], [4.0]), ["m_mm:mid"], [LIMIT], "grid",
                               tmp_path)
    assert _check_pngs(paths, tmp_path) == {"metrics_vs_rotation_rpm.png", "metrics_vs_force_kN.png",
                                            "window_m_mm_mid.png", "process_window.png"}


def test_a_grid_of_text_values_gets_its_maps(tmp_path):
    parameters = [{"name": "material", "unit": "", "values": ["steel", "Ti-6Al-4V"]},
                  {"name": "force_kN", "unit": "kN", "values": FORCE}]
    records = [{"variant": f"v{k + 1:03d}", "material": m, "force_kN": y, "status": "completed",
                "m_mm:mid": 10.0 * y + k, "acceptable": y > 3.0} for k, (m, y) in enumerate(itertools.product(
                    parameters[0]["values"], FORCE))]
    assert grid_table(parameters, records, "m_mm:mid")[2, 1] == 65.0  # (Ti-6Al-4V, 6 kN) is v006
    paths = render_sweep_plots(parameters, records, ["m_mm:mid"], [LIMIT], "grid", tmp_path)
    assert _check_pngs(paths, tmp_path) == {"metrics_vs_material.png", "metrics_vs_force_kN.png",
                                            "window_m_mm_mid.png", "process_window.png"}
