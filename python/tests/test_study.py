"""Studies from Python: rows, and resuming (finished runs are skipped)."""

from __future__ import annotations

import json

import rodbox

# Two wall tests of a 10 x 4 random backfill at two friction angles: seconds each.
TINY_STUDY = {
    "name": "tiny-friction",
    "parameter": "friction_deg",
    "values": [20.9, 30.9],
    "seeds": [1],
    "ordered": False,
    "random": True,
    "base": {
        "columns": 10,
        "layers": 4,
        "active_max_ratio": 0.005,
        "passive_max_ratio": 0.01,
        "settle_max_time_s": 0.1,
        "samples": 10,
    },
}


def _rows(x):
    """Rows as a list of dicts; a DataFrame's NaN (pandas' None) back to None."""
    if hasattr(x, "to_dict"):
        return x.astype(object).where(x.notna(), None).to_dict("records")
    return list(x)


def test_study_rows_and_resume(tmp_path):
    out = tmp_path / "study"
    seen = []
    rows = _rows(rodbox.study(TINY_STUDY, out=out, threads=1, progress=lambda f, p: seen.append(f)))
    runs = [r for r in rows if r["kind"] == "run"]
    assert sorted(r["value"] for r in runs) == [20.9, 30.9]
    assert all(r["packing"] == "random" and r["ka"] > 0 and r["k0"] >= 0 for r in runs), runs
    assert seen and seen[-1] == 1.0
    results = sorted((out / "runs").glob("*/result.json"))
    assert len(results) == 2
    stamps = {p: p.stat().st_mtime_ns for p in results}
    study_json = json.loads((out / "study.json").read_text())
    assert _rows(study_json["rows"]) == rows

    # the same folder again: nothing reruns, the rows are the same
    again = _rows(rodbox.study(TINY_STUDY, out=out, threads=1))
    assert again == rows
    assert {p: p.stat().st_mtime_ns for p in results} == stamps

    # one result lost: only that run is redone, with the same numbers
    lost = results[0]
    lost.unlink()
    third = _rows(rodbox.study(TINY_STUDY, out=out, threads=2))
    assert lost.exists()
    assert results[1].stat().st_mtime_ns == stamps[results[1]]
    assert third == rows
