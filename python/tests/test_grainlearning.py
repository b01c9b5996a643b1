"""GrainLearning drives rodbox (examples/python/grainlearning_calibrate.py) at a small budget:
the posterior must move toward the μ that made the recording, not just run."""

from __future__ import annotations

import importlib.util
import sys

import pytest

from conftest import REPO

try:
    import grainlearning  # noqa: F401
except ImportError as e:  # pragma: no cover - depends on the environment
    pytest.skip(f"grainlearning is not installed ({e}); pip install grainlearning", allow_module_level=True)


def _example():
    path = REPO / "examples" / "python" / "grainlearning_calibrate.py"
    spec = importlib.util.spec_from_file_location("grainlearning_calibrate", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


# scikit-learn (GrainLearning's Gaussian mixture) warns about a numpy deprecation at every sample
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_posterior_moves_toward_the_true_mu(tmp_path):
    ex = _example()
    mu_true = 0.35
    res = ex.calibrate(mu_true=mu_true, num_samples=6, num_iter=3, workdir=tmp_path)
    g = res["grainlearning"]["params"]["mu"]
    prior_error = abs(g["prior_mean"] - mu_true)
    post_error = abs(g["value"] - mu_true)
    print(ex.table(res))
    assert post_error < 0.5 * prior_error, (g, prior_error)
    lo, hi = g["interval"]
    assert lo <= mu_true <= hi, g
    assert hi - lo < 0.5 * (ex.MU_RANGE[1] - ex.MU_RANGE[0]), "the posterior is barely narrower than the prior"
    assert res["grainlearning"]["simulations"] == 2 * res["grainlearning"]["evaluations"]
    # rodbox's own calibration of the same recording, for the table
    rb = res["rodbox"]["params"]["mu"]
    assert rb["interval"][0] <= rb["value"] <= rb["interval"][1]
    assert abs(rb["value"] - mu_true) < prior_error
