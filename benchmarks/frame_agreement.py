"""Do two Monte Carlo frames of the same scene agree within their errors? (NumPy only.)

Two independent renders (different seeds, or different backends) of the same bins estimate the
same expectation; each bin carries its standard error. Over the bins both renders lit
(``err > 0`` in both), the pull ``z = (a − b) / √(σa² + σb²)`` is close to standard normal, so
``χ² = Σz²`` follows a χ² law with one degree of freedom per bin. A backend that mis-renders
shows as χ²/dof well above 1 or a few |z| far out; the integrated power's own z catches a
small bias spread over many bins.
"""

from __future__ import annotations

import math

import numpy as np


def pulls(a: np.ndarray, ea: np.ndarray, b: np.ndarray, eb: np.ndarray) -> np.ndarray:
    """Per-bin pulls over the bins lit in both renders (1-D)."""
    a, ea, b, eb = (np.asarray(x, float).ravel() for x in (a, ea, b, eb))
    lit = (ea > 0) & (eb > 0)
    return (a[lit] - b[lit]) / np.hypot(ea[lit], eb[lit])


def agreement(a: np.ndarray, ea: np.ndarray, b: np.ndarray, eb: np.ndarray,
              total_bins: slice = slice(None)) -> dict[str, float]:
    """χ²/dof, its p-value-free yardstick, max |z| and the integrated power's z.

    ``total_bins`` picks the bins that partition the detector for the integrated power (a
    marginal tally's row sums: its column sums and window count the same light again).

    ``chi2_sigma`` is how many standard deviations χ² lies above its mean ``dof`` (the χ²
    law's standard deviation is √(2·dof)); ``max_abs_z_expected`` is the largest |z| that
    ``dof`` standard-normal pulls reach with probability ½. The integrated z adds the bins'
    errors in quadrature (a path that deposits in several bins makes it a slight
    underestimate, so read |z| up to about 4 as agreement).
    """
    z = pulls(a, ea, b, eb)
    dof = int(z.size)
    a, ea, b, eb = (np.asarray(x, float).ravel()[total_bins] for x in (a, ea, b, eb))
    total_a, total_b = float(np.sum(a)), float(np.sum(b))
    se = math.hypot(float(np.sqrt(np.sum(ea**2))), float(np.sqrt(np.sum(eb**2))))
    chi2 = float(np.sum(z**2))
    return {
        "lit_bins": dof,
        "chi2_per_dof": chi2 / dof if dof else math.nan,
        "chi2_sigma": (chi2 - dof) / math.sqrt(2.0 * dof) if dof else math.nan,
        "max_abs_z": float(np.max(np.abs(z))) if dof else math.nan,
        "max_abs_z_expected": expected_max_abs_z(dof),
        "total_a": total_a, "total_b": total_b,
        "total_ratio": total_a / total_b if total_b else math.nan,
        "total_z": (total_a - total_b) / se if se > 0 else math.nan,
    }


def expected_max_abs_z(n: int) -> float:
    """Median of the largest |z| of ``n`` standard-normal draws: P(|z| < x)^n = ½."""
    if n < 1:
        return math.nan
    p = 0.5 ** (1.0 / n)  # P(|z| < x) for each draw
    lo, hi = 0.0, 40.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if math.erf(mid / math.sqrt(2.0)) < p else (lo, mid)
    return 0.5 * (lo + hi)


def agrees(stats: dict[str, float], sigma: float = 5.0) -> bool:
    """The verdict: χ² within ``sigma`` of its mean, no pull beyond the expected maximum plus
    2, and the integrated power within 4 σ."""
    if not stats["lit_bins"]:
        return False
    return (stats["chi2_sigma"] < sigma
            and stats["max_abs_z"] < stats["max_abs_z_expected"] + 2.0
            and abs(stats["total_z"]) < 4.0)
