"""The ``[electronics]`` section of a scene file: the detector's signal chain (docs/physics.md §8).

Photo-electrons = power on the active area [W] × exposure [s] × QE × λ/(hc); Poisson shot noise,
dark current, read noise, PRNU/DSNU fixed per unit by ``unit_seed``, full-well saturation, gain,
offset and an N-bit ADC. Exposure follows the Chum law T = 15 + 15·EXP ms (docs/hardware.md §1.9)
unless
``exposure_ms`` is given, or auto-exposure picks EXP. Every default below says where it comes
from; they describe a Hamamatsu S10226-class CMOS linear array (7.8 µm × 125 µm pixels).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from sunsim.description.base import StrictModel

Fraction = Annotated[float, Field(ge=0.0, le=1.0)]


class Electronics(StrictModel):
    """Detector electronics parameters (electrons e-, digital numbers DN, seconds/ms)."""

    # Photo-electrons per absorbed joule. None (default): integrated over the spectral band the
    # detector sees (sun × filter × silicon × the part's responsivity, docs/physics.md §8).
    # Set both to model a monochromatic source (a laser bench): QE·λ/(hc).
    wavelength_nm: Annotated[float, Field(gt=200.0, lt=1200.0)] | None = None
    quantum_efficiency: Annotated[float, Field(gt=0.0, le=1.0)] | None = None
    # Order of magnitude for a 975 µm² CMOS photodiode (S10226-class; the datasheet gives the
    # saturation as a voltage): the presets' OD-5 window and 15-30 ms exposures assume a
    # 1e5-1e6 e- well, and an unattenuated pixel at normal incidence collects ~4e5 e- in 15 ms.
    full_well_e: Annotated[float, Field(gt=0.0)] = 1.0e6
    # Large-capacitance CMOS linear-array pixels: a few hundred e- rms (dynamic range ~5000).
    read_noise_e: Annotated[float, Field(ge=0.0)] = 200.0
    # ~1e4 e-/s at 25 °C: 0.16 nA/cm² over a 975 µm² CMOS photodiode; 300 e- in 30 ms.
    dark_current_e_per_s: Annotated[float, Field(ge=0.0)] = 1.0e4
    # Photo-response non-uniformity, rms fraction (Hamamatsu CMOS arrays: ±10 % max, ~1 % rms).
    prnu_fraction: Annotated[float, Field(ge=0.0, le=0.5)] = 0.01
    # Dark-signal non-uniformity, rms offset in e- (fixed pattern, a fraction of the read noise).
    dsnu_e: Annotated[float, Field(ge=0.0)] = 50.0
    # ADC resolution: 8 bits (SUPARCO, docs/hardware.md §1.3); Chum sends 2 bytes per pixel (10-12
    # bits).
    adc_bits: Annotated[int, Field(ge=1, le=16)] = 8
    # Conversion gain (e-/DN); None maps the full well onto the ADC range above the offset.
    gain_e_per_dn: Annotated[float, Field(gt=0.0)] | None = None
    # Black-level pedestal (DN): keeps negative read-noise excursions from clipping at 0.
    offset_dn: Annotated[float, Field(ge=0.0)] = 4.0
    # Exposure: EXP byte of the Chum law T = 15 + 15·EXP ms (docs/hardware.md §1.9), or an
    # explicit time.
    # Neither given: EXP = 0 (15 ms), the shortest Chum exposure.
    exposure_code: Annotated[int, Field(ge=0, le=255)] | None = None
    # At most a minute: the Chum law's longest is 3.84 s (EXP 255); 1e30 ms is a typo.
    exposure_ms: Annotated[float, Field(gt=0.0, le=60_000.0)] | None = None
    # Auto-exposure: the largest EXP whose noise-free peak stays at or below this fraction of
    # the ADC range above the offset (a firmware choice; 0.7 leaves head-room for noise).
    auto_exposure: bool = False
    auto_exposure_target: Annotated[float, Field(gt=0.0, le=1.0)] = 0.7
    # Firmware settings of one design (docs/hardware.md §1.7). None (default): derived from the
    # nominal design by the sensor kind when a run starts (sunsim/sensors/settings.py; the slit
    # sensor's rule in sunsim/sensors/dss/settings.py), so a changed slit, height or glass gets
    # its own values instead of a preset's. A value given here is kept (and recorded as
    # explicit). A kind that derives nothing falls back to EXP 255, 5 % and no shape test
    # (sunsim/electronics/line_array.py).
    # The auto-exposure ceiling: the longest exposure (EXP byte) an in-field Sun can need.
    max_exposure_code: Annotated[int, Field(ge=0, le=255)] | None = None
    # "Not illuminated" when the peak signal above the offset is below this fraction of the
    # ADC range (the Chum unit then reports band centre 5, docs/hardware.md §1.9).
    illumination_threshold: Fraction | None = None
    # Sun presence by shape: a frame is lit only if at most this many pixels lie above half
    # its peak (above the offset). The slit's sun band is narrow, the sunlit Earth a plateau
    # over hundreds of pixels that brightness alone cannot always reject at the exposure
    # ceiling.
    sun_band_max_width_px: Annotated[int, Field(ge=1)] | None = None
    # Seeds the PRNU/DSNU maps: one value per physical unit.
    unit_seed: Annotated[int, Field(ge=0)] = 0

    @model_validator(mode="after")
    def _exposure_choice(self) -> Electronics:
        if (self.wavelength_nm is None) != (self.quantum_efficiency is None):
            raise ValueError("give wavelength_nm and quantum_efficiency together (a "
                             "monochromatic source), or neither (the spectral band)")
        if self.exposure_code is not None and self.exposure_ms is not None:
            raise ValueError("give either exposure_code or exposure_ms, not both")
        if self.auto_exposure and (self.exposure_code is not None or self.exposure_ms is not None):
            raise ValueError("auto_exposure picks the exposure; drop exposure_code/exposure_ms")
        if self.offset_dn >= 2**self.adc_bits - 1:
            raise ValueError("offset_dn must lie below the ADC full scale")
        return self
