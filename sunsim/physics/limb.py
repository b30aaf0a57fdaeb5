"""Limb-darkening laws as power terms (numpy only, so that a scene's law is checked at load
time without the solar model's scipy imports; :mod:`sunsim.physics.sun` uses them)."""

from __future__ import annotations

import numpy as np

LIMB_LAWS = ("none", "linear", "quadratic", "power")


def limb_terms(law: str, coefficients: tuple[float, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
    """The law as power terms: arrays ``(t_k, p_k)`` with I(μ)/I(1) = Σ t_k μ^{p_k}.

    Raises ``ValueError`` for an unknown law, a wrong coefficient count, or an intensity that is
    negative somewhere on the disk.
    """
    needed = {"none": 0, "linear": 1, "quadratic": 2, "power": 1}
    if law not in needed:
        raise ValueError(f"unknown limb-darkening law '{law}'; choose from {LIMB_LAWS}")
    if len(coefficients) != needed[law]:
        raise ValueError(f"'{law}' takes {needed[law]} coefficient(s), got {len(coefficients)}")
    if law == "none":
        t, p = [1.0], [0.0]
    elif law == "linear":
        (u,) = coefficients
        t, p = [1.0 - u, u], [0.0, 1.0]
    elif law == "quadratic":
        a, b = coefficients
        t, p = [1.0 - a - b, a + 2.0 * b, -b], [0.0, 1.0, 2.0]
    else:
        (alpha,) = coefficients
        if alpha < 0.0:
            raise ValueError("power-law exponent must be >= 0")
        t, p = [1.0], [float(alpha)]
    t_arr, p_arr = np.asarray(t, dtype=float), np.asarray(p, dtype=float)
    mu = np.linspace(0.0, 1.0, 1001)
    if np.any(_eval_terms(t_arr, p_arr, mu) < -1e-12):
        raise ValueError(f"limb-darkening law '{law}' {coefficients} is negative on the disk")
    return t_arr, p_arr


def _eval_terms(t: np.ndarray, p: np.ndarray, mu: np.ndarray) -> np.ndarray:
    mu = np.asarray(mu, dtype=float)
    return np.sum(t * np.power(mu[..., None], p), axis=-1)
