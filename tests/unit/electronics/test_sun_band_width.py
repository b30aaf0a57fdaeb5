"""Sun presence by shape (docs/hardware.md §1.7), on synthetic noise-free frames.

Rationale: at the exposure ceiling a sunlit Earth can pass the brightness threshold; the sun
band is narrow, the Earth a broad plateau, so ``sun_band_max_width_px`` decides.
Expected: a band no wider than the limit stays lit at any brightness above the threshold; a
plateau wider than the limit is unlit even at full scale; without the limit (None) only the
brightness test applies; the width test is scale-invariant (doubling the signal above the
offset changes nothing).
"""

import numpy as np
import pytest

from sunsim.description.electronics import Electronics
from sunsim.electronics.line_array import ElectronicsModel

LIMIT = 86


def _model(limit):
    return ElectronicsModel(Electronics(adc_bits=12, sun_band_max_width_px=limit,
                                        wavelength_nm=600.0, quantum_efficiency=0.5))


def _frame(width_px: int, height_dn: float, model: ElectronicsModel) -> np.ndarray:
    row = np.full(1024, model.params.offset_dn)
    row[500 - width_px // 2: 500 - width_px // 2 + width_px] += height_dn
    return row[None, None, :]  # (frame, row, col)


@pytest.mark.parametrize("height", [300.0, 3000.0])
def test_narrow_band_lit_broad_plateau_not(height):
    model = _model(LIMIT)
    assert model.illuminated(_frame(LIMIT, height, model))[0]
    assert not model.illuminated(_frame(LIMIT + 1, height, model))[0]
    assert not model.illuminated(_frame(400, height, model))[0]


def test_no_limit_is_brightness_only():
    model = _model(None)
    assert model.illuminated(_frame(400, 300.0, model))[0]
    assert not model.illuminated(_frame(10, 100.0, model))[0]  # below 5 % of the range


def test_width_rule_is_scale_invariant():
    model = _model(LIMIT)
    frames = np.concatenate([_frame(w, h, model) for w in (10, 80, 90, 300)
                             for h in (400.0, 800.0)])
    lit = model.illuminated(frames).reshape(4, 2)
    assert np.array_equal(lit[:, 0], lit[:, 1])
    assert lit[:, 0].tolist() == [True, True, False, False]
