"""Shot-noise Cramér–Rao bound on the band-centre position (docs/accuracy.md §3).

For independent pixels with expected signal ``λ_k(x0)`` and variance ``λ_k + σ_read² + q²/12``
(Poisson shot noise, Gaussian read noise, uniform quantisation), any unbiased estimator of the
band position ``x0`` obeys

    var(x̂) ≥ [ Σ_k (∂λ_k/∂x0)² / (λ_k + σ_read² + q²/12) ]⁻¹ .

Units: the shot-noise term ``λ_k`` is a variance only when ``λ_k`` counts electrons, so give
``signal``, ``sigma_read`` and ``quant_step`` in electrons. For DN, pass ``electrons_per_dn`` (the
conversion gain g): the shot variance becomes ``λ_k/g`` DN² and ``sigma_read`` and ``quant_step``
are then in DN. Positions are in pixels, so the bound is in px².
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sunsim.errors import SunsimInputError

#: The one definition of a dataset's ``crb_efficiency`` (the accuracy, study and tolerance
#: datasets'): what :func:`sunsim.sensors.dss.accuracy.efficiency_median` computes.
CRB_EFFICIENCY_DEFINITION = (
    "median over the test directions of crb_std_px² / var(band position) over the noise "
    "repeats: the Cramér–Rao variance bound over the estimator's variance; 1 = efficient; above "
    "1: a biased or quantisation-locked estimator; NaN with one repeat")

FloatArray = NDArray[np.float64]


def fisher_information(
    signal: ArrayLike,
    derivative: ArrayLike,
    *,
    sigma_read: float = 0.0,
    quant_step: float = 0.0,
    electrons_per_dn: float = 1.0,
) -> FloatArray:
    """Fisher information on ``x0``, in 1/px², summed over the last (pixel) axis.

    Args:
        signal: expected per-pixel signal ``λ_k``, shape ``(..., N)``, electrons (or DN, see the
            module docstring). Pixels with zero total variance (λ_k = 0, no read noise or
            quantisation) contribute nothing.
        derivative: ``∂λ_k/∂x0``, same unit per pixel, broadcastable with ``signal``.
        sigma_read: read-noise σ, same unit as ``signal``.
        quant_step: quantisation step q, same unit as ``signal`` (1 DN is ``g`` electrons).
        electrons_per_dn: conversion gain g when ``signal`` is in DN; 1 for electrons.
    """
    lam = np.asarray(signal, dtype=np.float64)
    dlam = np.asarray(derivative, dtype=np.float64)
    if lam.ndim == 0:
        raise SunsimInputError("signal must have shape (..., N)")
    if np.any(lam < 0) or not np.all(np.isfinite(lam)):
        raise SunsimInputError("expected signal must be finite and >= 0 in every pixel")
    if not electrons_per_dn > 0:
        raise SunsimInputError(f"electrons_per_dn must be > 0, got {electrons_per_dn}")
    if sigma_read < 0 or quant_step < 0:
        raise SunsimInputError("sigma_read and quant_step must be >= 0")
    variance = lam / electrons_per_dn + sigma_read**2 + quant_step**2 / 12.0
    # A pixel with zero variance has λ_k = 0; for a smooth λ ≥ 0 that is a minimum, where the
    # slope is 0 too, so it carries no information (any slope left there is rounding).
    safe = np.where(variance > 0, variance, 1.0)
    return np.sum(np.where(variance > 0, dlam**2 / safe, 0.0), axis=-1)


def crb_variance(
    signal: ArrayLike,
    derivative: ArrayLike,
    *,
    sigma_read: float = 0.0,
    quant_step: float = 0.0,
    electrons_per_dn: float = 1.0,
) -> FloatArray:
    """The Cramér–Rao bound on var(x̂), px², from the signal and its derivative arrays.

    Arguments as for :func:`fisher_information`; zero information gives an infinite bound.
    """
    info = fisher_information(
        signal, derivative, sigma_read=sigma_read, quant_step=quant_step,
        electrons_per_dn=electrons_per_dn,
    )
    with np.errstate(divide="ignore"):
        return 1.0 / info


def crb_variance_from_model(
    model: Callable[[FloatArray], ArrayLike],
    x0_px: ArrayLike,
    *,
    sigma_read: float = 0.0,
    quant_step: float = 0.0,
    electrons_per_dn: float = 1.0,
    step_px: float = 1e-3,
) -> FloatArray:
    """The Cramér–Rao bound, px², for a band model ``λ(x0)``, at band positions ``x0_px``.

    The derivative is the central difference ``(λ(x0+h) − λ(x0−h)) / 2h``.

    Args:
        model: maps band positions of shape ``(...)`` (pixels) to expected signals ``(..., N)``;
            it must accept arrays. Unit as for :func:`fisher_information`.
        x0_px: band positions, pixels, any shape.
        sigma_read, quant_step, electrons_per_dn: see :func:`fisher_information`.
        step_px: finite-difference step h, pixels.

    Returns:
        The bound, shape of ``x0_px``.
    """
    if not step_px > 0:
        raise SunsimInputError(f"step_px must be > 0, got {step_px}")
    x0 = np.asarray(x0_px, dtype=np.float64)
    lam = np.asarray(model(x0), dtype=np.float64)
    dlam = (
        np.asarray(model(x0 + step_px), dtype=np.float64)
        - np.asarray(model(x0 - step_px), dtype=np.float64)
    ) / (2.0 * step_px)
    return crb_variance(
        lam, dlam, sigma_read=sigma_read, quant_step=quant_step, electrons_per_dn=electrons_per_dn
    )


def efficiency(var_estimator: ArrayLike, crb: ArrayLike) -> FloatArray:
    """Statistical efficiency ``CRB / var(x̂)``, CRB the variance bound (dimensionless, ≤ 1 for
    an unbiased estimator).

    Args:
        var_estimator: the estimator's variance, px² (e.g. from Monte Carlo frames).
        crb: the bound, px², broadcastable.
    """
    var = np.asarray(var_estimator, dtype=np.float64)
    bound = np.asarray(crb, dtype=np.float64)
    if np.any(var <= 0) or np.any(bound < 0):
        raise SunsimInputError("estimator variance must be > 0 and the bound >= 0")
    return bound / var
