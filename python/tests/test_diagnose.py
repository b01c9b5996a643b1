"""rodbox.diagnose returns the CLI's diagnosis.json as a dict."""

from __future__ import annotations

import json

import numpy as np

import rodbox

BASE_ONLY = {"candidates": [], "rate_check": False, "refine2d_top": 0, "interval_seeds": 0, "golden_iters": 5}


def make_recordings(spec, folder, mu):
    full = rodbox.check(spec)
    full["model"]["material"]["contact"]["tangential"]["mu"] = mu
    r = rodbox.run(full)
    folder.mkdir()
    paths = []
    for t in r.tests:
        cols = t["curve"]["columns"]
        a = np.asarray(t["curve"]["rows"])
        pick = [cols.index(c) for c in ("shear_displacement_mm", "shear_stress_kpa", "vertical_displacement_mm")]
        p = folder / f"sigma_{round(t['normal_stress_kpa'] * 1000)}.csv"
        np.savetxt(p, a[:, pick], delimiter=",", header="shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm", comments="")
        paths.append(p)
    return paths


def test_diagnose_returns_the_written_diagnosis(tiny_shear, tmp_path):
    recs = make_recordings(tiny_shear, tmp_path / "rec", mu=0.3)
    phases = []
    d = rodbox.diagnose(tiny_shear, recs, config=BASE_ONLY, out=tmp_path / "diag", progress=lambda f, p: phases.append(p))
    on_disk = json.loads((tmp_path / "diag" / "diagnosis.json").read_text())
    assert d == on_disk
    assert (tmp_path / "diag" / "diagnosis.md").is_file()
    assert d["recordings"] == [p.name for p in recs]
    mu = d["base_mu"]
    assert 0.1 <= mu["interval"][0] <= mu["value"] <= mu["interval"][1] <= 1.0
    assert d["simulations"] > 0 and phases


def test_diagnose_defaults_list_the_settings():
    d = rodbox.diagnose_defaults()
    assert {"mu_range", "golden_iters", "candidates", "rate_check"} <= set(d)
    assert "scenario" not in d
    w = rodbox.diagnose_defaults("retaining_wall")
    assert "model_tolerance" in w
