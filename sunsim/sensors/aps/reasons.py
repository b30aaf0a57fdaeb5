"""Why an APS frame returns no angle: the checks made on the image (or the window around the
spot) before any spot algorithm runs (docs/accuracy.md §6; the codes are
:class:`sunsim.sensors.reasons.Reason`).

Per frame (..., rows, cols), in this order (the first that applies is recorded):

1. **dark**: the peak does not clear the frame's background (median) by 5 robust σ
   (1.4826·MAD), the slit checks' detection gate;
2. **too dim**: the peak above the offset is below the electronics' resolved
   ``illumination_threshold`` of the ADC range above it (the model's illumination rule);
3. **saturated**: a pixel reads the ADC ceiling;
4. **not band-like**: with the electronics' ``sun_band_max_width_px`` set, more pixels above
   half the peak than it allows (the model's own shape rule: a sunlit Earth, stray light);
5. **clipped**: a pixel on the frame's first or last row or column is above half the peak
   (above the background): the spot touches the edge of the array, or of the window an
   accuracy run reads, and its centroid is pulled inwards.

A frame that passes and still gets no angle is the algorithm's own refusal
(:attr:`Reason.ALGORITHM_REFUSED`, recorded by the accuracy run).
"""

from __future__ import annotations

import numpy as np

from sunsim.electronics.line_array import ElectronicsModel
from sunsim.sensors.dss.profiles import DEFAULT_DETECT_K_SIGMA, robust_background
from sunsim.sensors.reasons import Reason, first_reason


def edge_mask(frames: np.ndarray) -> np.ndarray:
    """Per frame (..., rows, cols): True on the first and last row and column."""
    rows, cols = frames.shape[-2:]
    mask = np.zeros((rows, cols), bool)
    mask[[0, -1], :] = True
    mask[:, [0, -1]] = True
    return mask


def spot_reasons(dn: np.ndarray, model: ElectronicsModel) -> np.ndarray:
    """Reason codes (int8, shape (...)) of APS frames or windows ``dn`` (..., rows, cols) read
    by ``model``; :attr:`Reason.VALID` where one whole spot lies inside the frame."""
    p = model.params
    frames = np.asarray(dn, dtype=np.float64)
    flat = frames.reshape(*frames.shape[:-2], -1)
    background, sigma = robust_background(np.rint(flat).astype(np.int64))
    peak = flat.max(axis=-1)
    range_dn = model.full_scale_dn - p.offset_dn
    half = (background + 0.5 * (peak - background))[..., None, None]
    checks = [
        (Reason.DARK, ~(peak > background + DEFAULT_DETECT_K_SIGMA * sigma)),
        (Reason.TOO_DIM, peak - p.offset_dn < model.illumination_threshold * range_dn),
        (Reason.SATURATED, np.any(flat >= model.full_scale_dn, axis=-1)),
    ]
    if model.sun_band_max_width_px is not None:
        width = np.count_nonzero(flat - p.offset_dn > 0.5 * (peak - p.offset_dn)[..., None],
                                 axis=-1)
        checks.append((Reason.NOT_BAND_LIKE, width > model.sun_band_max_width_px))
    checks.append((Reason.CLIPPED, np.any((frames > half) & edge_mask(frames), axis=(-2, -1))))
    return first_reason(*checks)
