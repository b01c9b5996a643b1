"""Small scenarios shared by the tests: a few dozen rods, a short shear, seconds to run."""

from __future__ import annotations

import copy
import json
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

# A direct shear of 5 x 4 rods, two normal stresses, 1 mm of shear, short consolidation.
TINY_SHEAR = {
    "scenario": "direct_shear",
    "normal_stresses_kpa": [27.24, 108.96],
    "packing": {"type": "hexagonal", "diameter_m": 0.006, "rods_per_layer": 5, "layers": 4},
    "gap_m": 0.001,
    "shear_displacement_m": 0.001,
    "record_interval_m": 5e-5,
    "consolidation": {"drag_duration_s": 0.03, "settle_duration_s": 0.015, "reference_duration_s": 0.005},
    "model": {"material": {"density": 2702.0, "thickness": 0.06}, "gravity": [0.0, 0.0], "local_damping": 0.7},
}


@pytest.fixture
def tiny_shear() -> dict:
    """A fresh copy of the tiny direct shear (tests may edit it)."""
    return copy.deepcopy(TINY_SHEAR)


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    """Runs the test in a temporary working directory."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def strip_clock(x):
    """The value without its wall-clock fields (they differ between two identical runs)."""
    if isinstance(x, dict):
        return {k: strip_clock(v) for k, v in x.items() if not k.endswith("wall_s")}
    if isinstance(x, list):
        return [strip_clock(v) for v in x]
    return x


def write_json(path: Path, obj) -> Path:
    path.write_text(json.dumps(obj), encoding="utf-8")
    return path


def cli_binary():
    """The release CLI, if this checkout has one built (building it here is too slow for CI)."""
    p = REPO / "target" / "release" / "rodbox"
    return p if p.is_file() and os.access(p, os.X_OK) else None
