"""Why a quadrant-photodiode readout returns no angle: the checks made on the four element
counts before any position law runs (docs/accuracy.md §6; the codes are
:class:`sunsim.sensors.reasons.Reason`).

Per readout (four elements A–D), in this order (the first that applies is recorded):

1. **dark**: the sum of the four elements does not clear the dark sum (dark current) by
   :data:`DETECT_K_SIGMA` times its noise (shot of the dark charge, TIA thermal, read and ADC
   noise, quantisation): no light above the noise;
2. **too dim**: the sum is below the photodiode chain's illumination threshold (the fraction
   ``threshold`` of the ADC range: :meth:`~sunsim.electronics.photodiode.Photodiode.read`'s
   lit flag);
3. **saturated**: an element reads the ADC ceiling.

A readout that passes and still gets no angle from a method (outside its fine region, a LUT
outside its table) is the method's own refusal, :attr:`Reason.ALGORITHM_REFUSED`, recorded by
the accuracy run (:func:`sunsim.sensors.reasons.with_refusals`).
"""

from __future__ import annotations

import numpy as np

from sunsim.electronics.photodiode import Photodiode
from sunsim.sensors.reasons import Reason, first_reason

#: Noise σ of the four-element sum above the dark sum that counts as light (as the slit checks').
DETECT_K_SIGMA = 5.0


def dark_gate_dn(diode: Photodiode) -> float:
    """Σ DN of the four elements below which a readout is dark: dark sum + k σ of the sum."""
    dark = float(diode.expected_dn(np.zeros(4)).sum())
    sigma = 2.0 * float(diode.noise_electrons(0.0)) / diode.lsb_e  # √4 elements
    return dark + DETECT_K_SIGMA * max(sigma, 1.0 / np.sqrt(12.0))


def element_reasons(dn: np.ndarray, diode: Photodiode) -> np.ndarray:
    """Reason codes (int8, shape (...)) of QPD readouts ``dn`` (..., 4) read by ``diode``;
    :attr:`Reason.VALID` where the readout is lit and no element is at the ceiling."""
    dn = np.asarray(dn, dtype=np.float64)
    total = dn.sum(axis=-1)
    return first_reason(
        (Reason.DARK, total <= dark_gate_dn(diode)),
        (Reason.TOO_DIM, total < diode.threshold * diode.top_dn),
        (Reason.SATURATED, np.any(dn >= diode.top_dn, axis=-1)),
    )

