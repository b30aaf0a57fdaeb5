"""Why a slit-sensor frame returns no angle: the checks a line-array firmware makes before it
trusts a band (docs/accuracy.md §6; the codes are :class:`sunsim.sensors.reasons.Reason`).

Per array profile, in this order (the first that applies is recorded):

1. **dark**: the peak does not clear the algorithms' detection gate, ``background + 5σ``
   (median and 1.4826·MAD, docs/hardware.md §1.8);
2. **too dim**: the peak above the offset is below the model's resolved
   ``illumination_threshold`` of the ADC range above it (the electronics' "not illuminated"
   rule);
3. **saturated**: a pixel reads the ADC ceiling: the band's top is cut, its centre unknown;
4. **not band-like**: more than the model's ``sun_band_max_width_px`` pixels above half the
   peak (a sunlit Earth or stray light, docs/hardware.md §1.7);
5. **two bands**: the pixels above half the peak form two or more runs, separated by more than
   :data:`MERGE_GAP_PX` pixels below it (one band's fringes never dip below half its peak);
6. **clipped**: a pixel at either end of the array is above half the peak: part of the band is
   off the array, and every centroid is pulled inwards.

Half the peak is counted above the profile's background (its median), as the algorithms count it.
"""

from __future__ import annotations

import numpy as np

from sunsim.electronics.line_array import ElectronicsModel
from sunsim.sensors.dss.profiles import DEFAULT_DETECT_K_SIGMA, robust_background
from sunsim.sensors.reasons import Reason, first_reason

#: Pixels below half the peak that still join two runs above it into one band (noise dips).
MERGE_GAP_PX = 2


def runs_above_half(profiles: np.ndarray, background: np.ndarray, peak: np.ndarray) -> np.ndarray:
    """Per profile (..., N): the number of runs of pixels above half the peak (above the
    background), runs closer than :data:`MERGE_GAP_PX` + 1 pixels counted as one."""
    above = profiles > (background + 0.5 * (peak - background))[..., None]
    flat = above.reshape(-1, above.shape[-1])
    out = np.zeros(flat.shape[0], dtype=int)
    for k, row in enumerate(flat):
        idx = np.flatnonzero(row)
        out[k] = 0 if idx.size == 0 else 1 + int(np.count_nonzero(np.diff(idx) > MERGE_GAP_PX + 1))
    return out.reshape(above.shape[:-1])


def profile_reasons(dn: np.ndarray, model: ElectronicsModel) -> np.ndarray:
    """Reason codes (int8, shape (...)) of line-array frames ``dn`` (..., rows, cols) read by
    ``model``; :attr:`Reason.VALID` where the frame holds one whole band the firmware trusts."""
    p = model.params
    frames = np.asarray(dn, dtype=np.float64)
    prof = frames.max(axis=-2)  # the brightest row: a band lights every row of a column alike
    background, sigma = robust_background(np.rint(prof).astype(np.int64))
    peak = prof.max(axis=-1)
    range_dn = model.full_scale_dn - p.offset_dn
    half = (background + 0.5 * (peak - background))[..., None]
    above_half = prof > half
    checks = [
        (Reason.DARK, ~(peak > background + DEFAULT_DETECT_K_SIGMA * sigma)),
        (Reason.TOO_DIM, peak - p.offset_dn < model.illumination_threshold * range_dn),
        (Reason.SATURATED, np.any(frames >= model.full_scale_dn, axis=(-2, -1))),
    ]
    if model.sun_band_max_width_px is not None:
        checks.append((Reason.NOT_BAND_LIKE,
                       np.count_nonzero(prof - p.offset_dn > 0.5 * (peak - p.offset_dn)[..., None],
                                        axis=-1) > model.sun_band_max_width_px))
    checks += [
        (Reason.TWO_BANDS, runs_above_half(prof, background, peak) >= 2),
        (Reason.CLIPPED, above_half[..., 0] | above_half[..., -1]),
    ]
    return first_reason(*checks)
