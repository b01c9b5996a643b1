"""Same spec, same numbers: between two Python runs, and against the CLI when it is built."""

from __future__ import annotations

import json
import subprocess

import pytest

import rodbox
from conftest import cli_binary, strip_clock, write_json


def test_two_runs_give_identical_numbers(tiny_shear):
    a = rodbox.run(tiny_shear)
    b = rodbox.run(tiny_shear)
    assert strip_clock(a.data) == strip_clock(b.data)
    # and the arrays, bit for bit
    for k, v in a.curves.items():
        assert (v == b.curves[k]).all(), k


def test_a_changed_parameter_changes_the_numbers(tiny_shear):
    a = rodbox.run(tiny_shear)
    full = rodbox.check(tiny_shear)
    full["model"]["material"]["contact"]["tangential"]["mu"] = 0.2
    b = rodbox.run(full)
    assert a.tests[0]["peak_stress_kpa"] != b.tests[0]["peak_stress_kpa"]


def test_same_numbers_as_the_cli(tiny_shear, tmp_path):
    """The result equals the CLI's result.json when target/release/rodbox exists (it is not built
    here: too slow for CI); otherwise the result equals the result.json the library writes."""
    spec = write_json(tmp_path / "tiny.json", tiny_shear)
    r = rodbox.run(spec, out=tmp_path / "py")
    cli = cli_binary()
    if cli is None:
        library = json.loads((tmp_path / "py" / "result.json").read_text())
        assert strip_clock(library) == strip_clock(r.data)
        pytest.skip("target/release/rodbox is not built: compared with the library's result.json only")
    subprocess.run([str(cli), "run", str(spec), "--out", str(tmp_path / "cli"), "--quiet"], check=True, timeout=600)
    on_disk = json.loads((tmp_path / "cli" / "result.json").read_text())
    on_disk.pop("rodbox_version", None)
    mine = dict(r.data)
    mine.pop("rodbox_version", None)
    assert strip_clock(on_disk) == strip_clock(mine)
