"""The Python API: result attributes, numpy curves with units in the names, files, progress."""

from __future__ import annotations

import json

import numpy as np
import pytest

import rodbox
from conftest import REPO, strip_clock, write_json


def test_run_returns_headline_attributes_and_numpy_curves(tiny_shear):
    r = rodbox.run(tiny_shear)
    assert r.scenario == "direct_shear"
    assert r.partial is False
    assert r.n_particles == 5 * 2 + 4 * 2  # rows of 5 and 4 rods, alternately
    assert len(r.tests) == 2
    # the envelope through the origin of two peaks: a friction angle, not a placeholder
    assert 5.0 < r.phi_origin_deg < 80.0
    assert set(r.mohr_coulomb) >= {"phi_deg", "c_kpa"}
    # curves.csv's columns, units in the names
    assert r.columns[:4] == ["normal_stress_kpa", "shear_displacement_mm", "shear_stress_kpa", "vertical_displacement_mm"]
    c = r.curves
    assert list(c) == r.columns
    n = len(c["shear_displacement_mm"])
    assert n == sum(len(t["curve"]["rows"]) for t in r.tests) and n > 10
    for name, a in c.items():
        assert isinstance(a, np.ndarray) and a.dtype == float and a.shape == (n,), name
        assert np.all(np.isfinite(a)), name
    assert set(np.unique(c["normal_stress_kpa"])) == {27.24, 108.96}
    # the peak reported is the curve's largest shear stress at that normal stress
    first = c["normal_stress_kpa"] == 27.24
    assert r.tests[0]["peak_stress_kpa"] == pytest.approx(c["shear_stress_kpa"][first].max(), rel=1e-9)
    with pytest.raises(AttributeError, match="no field"):
        r.not_a_field
    assert "direct_shear" in repr(r)


def test_dataframe_has_the_csv_columns(tiny_shear):
    pd = pytest.importorskip("pandas", reason="pandas is optional")
    r = rodbox.run(tiny_shear)
    df = r.to_dataframe()
    assert list(df.columns) == r.columns
    assert len(df) == len(r.curves["shear_stress_kpa"])


def test_a_path_gives_the_same_result_as_the_dict(tiny_shear, tmp_path):
    a = rodbox.run(tiny_shear)
    b = rodbox.run(write_json(tmp_path / "tiny.json", tiny_shear))
    assert strip_clock(a.data) == strip_clock(b.data)


def test_out_writes_the_cli_files(tiny_shear, tmp_path):
    r = rodbox.run(tiny_shear, out=tmp_path / "res")
    for f in ["result.json", "curves.csv", "report.md"]:
        assert (tmp_path / "res" / f).is_file(), f
    on_disk = json.loads((tmp_path / "res" / "result.json").read_text())
    assert strip_clock(on_disk) == strip_clock(r.data)
    header = (tmp_path / "res" / "curves.csv").read_text().splitlines()[0]
    assert header.split(",") == r.columns


def test_progress_callback_is_called_with_fractions_and_phases(tiny_shear):
    seen = []
    rodbox.run(tiny_shear, progress=lambda f, phase: seen.append((f, phase)))
    assert seen, "the callback was never called"
    fractions = [f for f, _ in seen]
    assert all(0.0 <= f <= 1.0 for f in fractions)
    assert fractions[-1] > 0.9, fractions[-5:]
    assert all(isinstance(p, str) and p for _, p in seen)


def test_a_raising_progress_callback_stops_the_run(tiny_shear):
    def stop(f, phase):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        rodbox.run(tiny_shear, progress=stop)


def test_check_fills_defaults_without_running(tiny_shear):
    full = rodbox.check(tiny_shear)
    assert full["scenario"] == "direct_shear"
    assert full["platen_mass_kg"] == 0.5  # a default the dict does not give
    assert full["model"]["material"]["contact"]["normal"]["kn"] > 0


def test_the_repository_scenario_loads():
    full = rodbox.check(REPO / "studies" / "direct-shear.json")
    assert full["normal_stresses_kpa"] == [27.24, 54.48, 108.96, 217.93]
