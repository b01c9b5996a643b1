"""Ctrl-C during a run returns the partial result, marked partial, with a warning."""

from __future__ import annotations

import signal
import threading
import time

import pytest

import rodbox


@pytest.mark.skipif(not hasattr(signal, "raise_signal"), reason="needs signal.raise_signal")
def test_sigint_during_a_run_returns_a_partial_result(tiny_shear):
    # long enough to be interrupted: 30 mm of shear at a tenth of the default speed. At the
    # default speed a fast build lost a rod of this tiny specimen (about 7 mm in) before a 1 s
    # timer fired; at 0.5 mm/s that point is ten times further away in steps
    tiny_shear["normal_stresses_kpa"] = [27.24]
    tiny_shear["shear_displacement_m"] = 0.03
    tiny_shear["shear_speed_m_per_s"] = 0.0005
    phases = []
    timer = threading.Timer(0.5, signal.raise_signal, args=(signal.SIGINT,))
    # a shell that starts a job in the background makes it ignore SIGINT, and Python keeps that:
    # Ctrl-C is Python's own handler here, whatever the test runner inherited
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    t0 = time.monotonic()
    timer.start()
    try:
        with pytest.warns(rodbox.PartialResultWarning):
            r = rodbox.run(tiny_shear, progress=lambda f, p: phases.append(f))
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    elapsed = time.monotonic() - t0
    assert r.partial is True
    assert elapsed < 60, f"the run did not stop promptly ({elapsed:.1f} s)"
    # it stopped before the end: fewer records than the full shear would have (600 + 1)
    rows = len(r.curves["shear_displacement_mm"])
    assert rows < 0.5 * 601, rows
    assert max(phases) < 0.9


def test_without_interrupt_the_same_scenario_is_not_partial(tiny_shear):
    r = rodbox.run(tiny_shear)
    assert r.partial is False and all(t["complete"] for t in r.tests)
