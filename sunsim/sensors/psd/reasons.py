"""Why a PSD readout returns no angle: the checks on the four electrode counts before any
position law runs (docs/psd.md; the codes are :class:`sunsim.sensors.reasons.Reason`).

In this order (the first that applies is recorded):

1. **dark**: ΣDN does not clear the dark sum by :data:`DETECT_K_SIGMA` times the sum's noise;
2. **too dim**: ΣDN is below the chain's illumination threshold (``threshold`` of one channel's
   range);
3. **saturated**: an electrode reads the ADC ceiling (its current is then unknown).

A readout that passes and still gets no angle (a position off the active area, a law outside
its calibrated range) is the algorithm's refusal, :attr:`Reason.ALGORITHM_REFUSED`.
"""

from __future__ import annotations

import numpy as np

from sunsim.sensors.psd.part import PSDDevice
from sunsim.sensors.reasons import Reason, first_reason

#: Noise σ of the four-electrode sum above the dark sum that counts as light.
DETECT_K_SIGMA = 5.0


def dark_gate_dn(device: PSDDevice) -> float:
    """ΣDN below which a readout is dark: dark sum + k σ of the sum."""
    chain = device.chain
    dark_i = device.network.currents(0.0 * device.network.shares[0], chain.dark_current_a)
    sigma = float(np.sqrt(np.sum(chain.noise_a(dark_i) ** 2))) / chain.lsb_a
    return float(device.dark_dn().sum()) + DETECT_K_SIGMA * max(sigma, 1.0 / np.sqrt(12.0))


def electrode_reasons(dn: np.ndarray, device: PSDDevice) -> np.ndarray:
    """Reason codes (int8, shape (…)) of readouts ``dn`` (…, 4)."""
    dn = np.asarray(dn, dtype=np.float64)
    total = dn.sum(axis=-1)
    chain = device.chain
    return first_reason(
        (Reason.DARK, total <= dark_gate_dn(device)),
        (Reason.TOO_DIM, total < chain.threshold * chain.top_dn),
        (Reason.SATURATED, np.any(dn >= chain.top_dn, axis=-1)),
    )
