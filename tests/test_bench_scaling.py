"""bench scaling's exponent fit on closed-form costs (the bench itself only reports)."""

import numpy as np
import pytest

from depthnav.bench.scaling import fit_exponent


@pytest.mark.parametrize("k", [0.5, 1.0, 1.5, 2.0])
def test_fit_exponent_recovers_a_power_law(k):
    sizes = np.array([320 * 240, 640 * 480, 960 * 720, 1280 * 960], float)
    assert fit_exponent(sizes, 3.0e-6 * sizes**k) == pytest.approx(k, abs=1e-9)


def test_fit_exponent_of_noisy_linear_cost():
    rng = np.random.default_rng(0)
    sizes = np.geomspace(1e3, 1e6, 12)
    times = 2e-5 * sizes * np.exp(rng.normal(0, 0.05, sizes.size))
    assert fit_exponent(sizes, times) == pytest.approx(1.0, abs=0.05)
