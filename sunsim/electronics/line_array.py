"""Detector electronics: optical power per pixel (W) to digital numbers (docs/physics.md §8).

Per pixel, with exposure T (s) and effective wavelength λ:

    mean charge  λ_e = P·T·QE·λ/(hc)·(1 + PRNU) + I_dark·T           (e-)
    charge       n   = min(Poisson(λ_e), full well)
    DN           = clip(round((n + DSNU + N(0, σ_read)) / gain + offset), 0, 2^bits − 1)

PRNU (fractional gain map) and DSNU (e- offset map) are fixed per unit: drawn from ``unit_seed``
(and the detector index) only. Temporal noise comes from the frame seed, so a given seed gives
the same frame. Arrays are (..., rows, cols): leading axes are independent frames that share
the unit's fixed pattern.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sunsim.constants import (
    C_LIGHT_M_S,
    CHUM_BASE_MS,
    CHUM_STEP_MS,
    H_PLANCK_J_S,
    NM_TO_M,
    chum_exposure_ms,
)
from sunsim.description.electronics import Electronics
from sunsim.description.model import SensorDescription
from sunsim.transport.spectrum import DetectorBand

#: Neutral fallbacks of the design-derived ``[electronics]`` fields (None in the scene) for a
#: sensor kind that derives nothing (sunsim/sensors/settings.py): no exposure ceiling below
#: the EXP byte's top, the Chum unit's 5 % "not illuminated" rule, no shape test.
FALLBACK_MAX_EXPOSURE_CODE = 255
FALLBACK_ILLUMINATION_THRESHOLD = 0.05
FALLBACK_SUN_BAND_MAX_WIDTH_PX: int | None = None


@dataclass(frozen=True)
class CountsFrame:
    """One rendered frame set.

    ``dn``: integer pixels (uint16), shape of the input power. ``exposure_s`` and
    ``exposure_code`` (None for an explicit exposure time): per frame, shape (...).
    ``illuminated``: per frame, False when the peak signal is below the threshold.
    ``saturated``: per pixel, full well or ADC ceiling reached.
    """

    dn: np.ndarray
    exposure_s: np.ndarray
    exposure_code: np.ndarray | None
    illuminated: np.ndarray
    saturated: np.ndarray


class ElectronicsModel:
    """The signal chain of one detector unit, built from an :class:`Electronics` section."""

    def __init__(self, params: Electronics | None = None, detector_index: int = 0, *,
                 electrons_per_joule: float | None = None) -> None:
        self.params = params or Electronics()
        self.detector_index = int(detector_index)
        self._electrons_per_joule = electrons_per_joule

    @classmethod
    def from_scene(cls, desc: SensorDescription, detector_index: int = 0, *,
                   wavelength_nm: float | None = None) -> ElectronicsModel:
        """The electronics of detector ``detector_index`` of a description: its
        ``[electronics]`` section, and the photo-electrons per joule of the spectral band the
        detector sees (or of ``wavelength_nm`` alone, for a monochromatic render)."""
        band = DetectorBand.of(desc, detector_index, wavelength_nm=wavelength_nm)
        return cls(desc.electronics, detector_index,
                   electrons_per_joule=band.electrons_per_joule())

    # ------------------------------------------------------------------ constants
    # The design-derived settings as this model applies them: the scene's value, or the
    # neutral fallback when it leaves the field None (a run fills them in first).
    @property
    def max_exposure_code(self) -> int:
        """Auto-exposure ceiling (EXP byte)."""
        v = self.params.max_exposure_code
        return FALLBACK_MAX_EXPOSURE_CODE if v is None else v

    @property
    def illumination_threshold(self) -> float:
        """Least peak above the offset of a lit frame, as a fraction of the range above it."""
        v = self.params.illumination_threshold
        return FALLBACK_ILLUMINATION_THRESHOLD if v is None else v

    @property
    def sun_band_max_width_px(self) -> int | None:
        """Most pixels above half the peak of a lit frame; None: no shape test."""
        v = self.params.sun_band_max_width_px
        return FALLBACK_SUN_BAND_MAX_WIDTH_PX if v is None else v

    @property
    def full_scale_dn(self) -> int:
        """Largest ADC code, 2^bits − 1."""
        return 2**self.params.adc_bits - 1

    @property
    def gain_e_per_dn(self) -> float:
        """Conversion gain (e-/DN); by default the full well spans the range above the offset."""
        p = self.params
        if p.gain_e_per_dn is not None:
            return p.gain_e_per_dn
        return p.full_well_e / (self.full_scale_dn - p.offset_dn)

    @property
    def electrons_per_joule(self) -> float:
        """Photo-electrons per joule absorbed on the active area (e-/J): QE·λ/(hc) when the
        section sets a monochromatic source, else the band-weighted value it was built with."""
        p = self.params
        if p.wavelength_nm is not None:
            return p.quantum_efficiency * p.wavelength_nm * NM_TO_M / (H_PLANCK_J_S * C_LIGHT_M_S)
        if self._electrons_per_joule is None:
            raise ValueError("electronics without a spectral band: build it with from_scene(), "
                             "or set wavelength_nm and quantum_efficiency")
        return self._electrons_per_joule

    def fixed_pattern(self, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """(PRNU gain map (fraction), DSNU offset map (e-)) of this unit for a pixel grid.

        Fixed per unit, so drawn once per grid shape and kept (read-only).
        """
        cache = self.__dict__.setdefault("_fixed_patterns", {})
        key = tuple(shape)
        if key not in cache:
            rng = np.random.default_rng(np.random.SeedSequence([self.params.unit_seed,
                                                                self.detector_index]))
            prnu = self.params.prnu_fraction * rng.standard_normal(key)
            dsnu = self.params.dsnu_e * rng.standard_normal(key)
            prnu.flags.writeable = dsnu.flags.writeable = False
            cache[key] = (prnu, dsnu)
        return cache[key]

    @staticmethod
    def _grid(power: np.ndarray) -> tuple[int, ...]:
        return power.shape[-2:] if power.ndim >= 2 else power.shape

    def illuminated(self, dn: np.ndarray) -> np.ndarray:
        """Per frame: whether the frame holds a sun band. The peak above the offset must reach
        ``illumination_threshold`` of the ADC range above it (the Chum unit's "not illuminated"
        rule) and, with ``sun_band_max_width_px`` set, no more than that many pixels may lie
        above half the peak (docs/hardware.md §1.7).

        The width test is the one that rejects the sunlit Earth: at the exposure ceiling its
        plateau can pass the brightness test, but it spans hundreds of pixels where the Sun's
        band, wave optics and the FOV corner included, spans a few tens. Counting pixels (not
        one contiguous run) keeps a plateau broken up by clouds or the limb just as wide.
        """
        p = self.params
        dn = np.asarray(dn, dtype=float)
        axes = tuple(range(dn.ndim - len(self._grid(dn)), dn.ndim))
        above = dn - p.offset_dn
        peak = np.max(above, axis=axes)
        lit = peak >= self.illumination_threshold * (self.full_scale_dn - p.offset_dn)
        if self.sun_band_max_width_px is not None:
            half = np.expand_dims(0.5 * peak, axes)
            width = np.count_nonzero(above > half, axis=axes)
            lit = lit & (width <= self.sun_band_max_width_px)
        return np.asarray(lit)

    # ------------------------------------------------------------------ noise-free model
    def mean_electrons(self, power_w: np.ndarray, exposure_s: np.ndarray | float) -> np.ndarray:
        """Expected collected charge (e-) before saturation, fixed pattern included."""
        power = np.asarray(power_w, dtype=float)
        prnu, _ = self.fixed_pattern(self._grid(power))
        t = self._per_frame(exposure_s, power)
        photo = power * t * self.electrons_per_joule * np.clip(1.0 + prnu, 0.0, None)
        return np.clip(photo, 0.0, None) + self.params.dark_current_e_per_s * t

    def expected_dn(self, power_w: np.ndarray, exposure_s: np.ndarray | float) -> np.ndarray:
        """Noise-free DN (float, unrounded): mean charge, full well, DSNU, gain, offset, clip."""
        power = np.asarray(power_w, dtype=float)
        _, dsnu = self.fixed_pattern(self._grid(power))
        n = np.minimum(self.mean_electrons(power, exposure_s), self.params.full_well_e)
        dn = (n + dsnu) / self.gain_e_per_dn + self.params.offset_dn
        return np.clip(dn, 0.0, self.full_scale_dn)

    def _per_frame(self, value: np.ndarray | float, power: np.ndarray) -> np.ndarray:
        v = np.asarray(value, dtype=float)
        lead = power.ndim - len(self._grid(power))
        return v.reshape(v.shape + (1,) * (power.ndim - v.ndim)) if v.ndim <= lead else v

    # ------------------------------------------------------------------ exposure
    def auto_exposure_code(self, power_w: np.ndarray) -> np.ndarray:
        """Largest EXP (per frame) whose noise-free peak stays at or below the target fraction
        of the range above the offset (and of the full well); 0 if even EXP = 0 exceeds it."""
        p = self.params
        power = np.asarray(power_w, dtype=float)
        grid = self._grid(power)
        prnu, dsnu = self.fixed_pattern(grid)
        rate = (power * self.electrons_per_joule * np.clip(1.0 + prnu, 0.0, None)
                + p.dark_current_e_per_s)
        span_e = min(p.full_well_e, (self.full_scale_dn - p.offset_dn) * self.gain_e_per_dn)
        target = p.auto_exposure_target * span_e - dsnu
        with np.errstate(divide="ignore", invalid="ignore"):
            t_pix = np.where(rate > 0.0, target / rate, np.inf)
        axes = tuple(range(power.ndim - len(grid), power.ndim))
        t_max_ms = np.min(t_pix, axis=axes) * 1e3
        code = np.floor((t_max_ms - CHUM_BASE_MS) / CHUM_STEP_MS)
        ceiling = self.max_exposure_code
        return np.clip(np.nan_to_num(code, posinf=ceiling), 0, ceiling).astype(int)

    def resolve_exposure(self, power_w: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Per-frame (exposure (s), EXP code or None) from the scene's exposure settings."""
        p = self.params
        power = np.asarray(power_w, dtype=float)
        lead = power.shape[: power.ndim - len(self._grid(power))]
        if p.exposure_ms is not None:
            return np.full(lead, p.exposure_ms * 1e-3), None
        if p.auto_exposure:
            code = self.auto_exposure_code(power)
        else:
            code = np.full(lead, p.exposure_code or 0, dtype=int)
        return chum_exposure_ms(code) * 1e-3, code

    # ------------------------------------------------------------------ rendering
    def render(self, power_w: np.ndarray, seed: int,
               exposure_s: np.ndarray | float | None = None) -> CountsFrame:
        """Noisy frame(s) from per-pixel power on the active area (W), shape (..., rows, cols).

        ``exposure_s`` overrides the scene's exposure (s; scalar or per frame). Deterministic
        for a given ``seed`` (and unit seed / detector index).
        """
        p = self.params
        power = np.asarray(power_w, dtype=float)
        if np.any(power < 0.0) or not np.all(np.isfinite(power)):
            raise ValueError("power_w must be finite and non-negative")
        if exposure_s is None:
            t, code = self.resolve_exposure(power)
        else:
            t, code = np.asarray(exposure_s, dtype=float), None
        grid = self._grid(power)
        _, dsnu = self.fixed_pattern(grid)
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), self.detector_index]))
        lam = self.mean_electrons(power, t)
        charge = rng.poisson(lam).astype(float)
        full = charge >= p.full_well_e
        charge = np.minimum(charge, p.full_well_e)
        volts = charge + dsnu + p.read_noise_e * rng.standard_normal(power.shape)
        dn = np.clip(np.rint(volts / self.gain_e_per_dn + p.offset_dn), 0, self.full_scale_dn)
        lit = self.illuminated(dn)
        return CountsFrame(dn=dn.astype(np.uint16),
                           exposure_s=np.broadcast_to(t, lit.shape).copy(),
                           exposure_code=code, illuminated=lit,
                           saturated=full | (dn >= self.full_scale_dn))
