"""Errors are Python exceptions carrying the library's field/value/range message."""

from __future__ import annotations

import pytest

import rodbox


def test_out_of_range_field_is_an_input_error_naming_the_field(tiny_shear):
    tiny_shear["shear_speed_m_per_s"] = -1.0
    with pytest.raises(rodbox.InputError) as e:
        rodbox.run(tiny_shear)
    msg = str(e.value)
    assert "shear_speed_m_per_s" in msg and "-1" in msg and "allowed" in msg, msg
    assert isinstance(e.value, ValueError) and isinstance(e.value, rodbox.RodboxError)


def test_nested_field_is_named_with_its_path(tiny_shear):
    full = rodbox.check(tiny_shear)
    full["model"]["material"]["contact"]["normal"]["kn"] = 0.0
    with pytest.raises(ValueError, match=r"model\.material\.contact\.normal\.kn` = 0 is out of range: allowed > 0"):
        rodbox.run(full)


def test_unknown_field_is_named(tiny_shear):
    tiny_shear["model"]["material"]["kn"] = 1e7
    with pytest.raises(rodbox.InputError, match=r"model\.material.*unknown field `kn`"):
        rodbox.run(tiny_shear)


def test_wrong_type_names_the_json_path(tiny_shear):
    tiny_shear["consolidation"]["drag_duration_s"] = "long"
    with pytest.raises(rodbox.InputError, match=r"consolidation\.drag_duration_s"):
        rodbox.run(tiny_shear)


def test_unknown_scenario_is_an_input_error(tiny_shear):
    tiny_shear["scenario"] = "triaxial"
    with pytest.raises(rodbox.InputError, match="triaxial"):
        rodbox.check(tiny_shear)


def test_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(OSError, match="nope.json"):
        rodbox.run(tmp_path / "nope.json")


def test_non_spec_type_is_a_type_error():
    with pytest.raises(TypeError):
        rodbox.run(42)


def test_bad_study_threads_and_name(tmp_path):
    with pytest.raises(rodbox.InputError, match="threads"):
        rodbox.study("friction", out=tmp_path, threads=0)
    with pytest.raises(rodbox.InputError, match="no-such-study"):
        rodbox.study("no-such-study", out=tmp_path)


def test_diagnose_rejects_a_biaxial_scenario_and_unknown_settings(tiny_shear, tmp_path):
    rec = tmp_path / "sigma_27240.csv"
    rec.write_text("shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm\n0,0,0\n0.1,5,0\n0.2,8,0.01\n0.3,9,0.02\n")
    with pytest.raises(rodbox.InputError, match="biaxial"):
        rodbox.diagnose({"scenario": "biaxial"}, [rec])
    with pytest.raises(rodbox.InputError, match="not_a_setting"):
        rodbox.diagnose(tiny_shear, [rec], config={"not_a_setting": 1})
