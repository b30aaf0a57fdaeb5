"""The frame-agreement statistics of benchmarks/device_cuda.py on frames of known law."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
from frame_agreement import agreement, agrees, expected_max_abs_z


def _frames(seed: int, bias: float = 0.0, n: int = 4000):
    """Two Gaussian renders of the same expectation (a band on a dark background)."""
    rng = np.random.default_rng(seed)
    truth = np.where(np.arange(n) % 10 < 3, 1.0, 0.0)
    err = np.where(truth > 0, 0.02, 0.0)
    a = truth + err * rng.standard_normal(n)
    b = truth * (1.0 + bias) + err * rng.standard_normal(n)
    return a, err, b, err


def test_independent_renders_agree():
    stats = agreement(*_frames(1))
    assert stats["lit_bins"] == 1200  # dark bins carry no error and are left out
    # χ²/dof has standard deviation √(2/dof) ≈ 0.041
    assert abs(stats["chi2_per_dof"] - 1.0) < 5 * math.sqrt(2 / 1200)
    assert agrees(stats)


def test_a_one_percent_bias_is_caught():
    stats = agreement(*_frames(2, bias=0.01))
    assert abs(stats["total_z"]) > 4
    assert not agrees(stats)


def test_expected_maximum_pull_matches_the_normal_law():
    # one draw: the median |z| is 0.6745; for n draws, P(max |z| < x) = erf(x/√2)^n = ½
    assert abs(expected_max_abs_z(1) - 0.6745) < 1e-3
    x = expected_max_abs_z(1000)
    assert abs(math.erf(x / math.sqrt(2)) ** 1000 - 0.5) < 1e-6
