"""Analogue photodiode elements (a quadrant photodiode): power → photocurrent → TIA → ADC counts.

Per element, over the integration (averaging) time T (s) the ADC sees, with the photocurrent
I = P·e·η (η: photo-electrons per absorbed joule of the detector's band, so e·η is the
responsivity in A/W) and everything counted in electrons collected over T:

    mean          n̄   = P·T·η + I_dark·T/e                                        (e-)
    shot noise    σ²_shot = n̄                               (Poisson, 2·e·I·B with B = 1/(2T))
    TIA thermal   σ²_th   = 4·k·T_K·B·T²/(R_f·e²) = 2·k·T_K·T/(R_f·e²)     (Johnson noise of R_f)
    ADC           DN = clip(round(n/q_LSB + N(0, σ_ADC)), 0, 2^bits − 1),  q_LSB = q_fs/(2^bits − 1)

The feedback resistor R_f maps the full-scale photocurrent I_fs = q_fs·e/T onto the ADC
reference, R_f = V_ref/I_fs; q_fs is the charge of the whole spot on one element at normal
incidence (a gain no element can exceed). The electronics section's ``read_noise_e`` adds as an
input-referred amplifier noise. All temporal noise is drawn per frame from the frame seed; the
Monte Carlo error of the rendered power is not part of it (:mod:`sunsim.sensors.convergence`).

Defaults (no scene field carries them yet; each is a designer's plausible value):

- ``adc_noise_lsb = 0.5``: input-referred transition noise of a 12-bit microcontroller SAR ADC;
  with quantisation (1/√12 LSB) it gives 0.58 LSB rms, ENOB ≈ 11.0 bits, the typical figure of
  such ADCs' datasheets.
- ``adc_reference_v = 3.3``: a 3.3 V microcontroller's ADC reference.
- ``temperature_k = 293.15``: a bench at 20 °C.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sunsim.constants import E_CHARGE_C, K_BOLTZMANN_J_K
from sunsim.description.model import SensorDescription
from sunsim.electronics.line_array import ElectronicsModel

#: Integration time (s) when the scene's ``electronics.exposure_ms`` is not set.
DEFAULT_INTEGRATION_S = 1.0e-3


@dataclass(frozen=True)
class Photodiode:
    """Photodiode elements read through a transimpedance amplifier and an ADC.

    ``electrons_per_joule`` (e-/J), ``integration_s`` (s), ``dark_e_per_s`` (e-/s),
    ``read_noise_e`` (e- rms, input-referred), ``full_scale_e`` (e- at the ADC's full scale),
    ``bits``, ``threshold`` (lit when Σ DN reaches this fraction of the range),
    ``adc_noise_lsb`` (LSB rms), ``adc_reference_v`` (V), ``temperature_k`` (K).
    """

    electrons_per_joule: float
    integration_s: float
    dark_e_per_s: float
    read_noise_e: float
    full_scale_e: float
    bits: int
    threshold: float
    adc_noise_lsb: float = 0.5
    adc_reference_v: float = 3.3
    temperature_k: float = 293.15

    @classmethod
    def from_scene(cls, desc: SensorDescription, full_scale_w: float,
                   detector_index: int = 0) -> Photodiode:
        """From the scene's ``[electronics]`` section and the detector's spectral band;
        ``full_scale_w`` (W) is the element power that reads full scale."""
        model = ElectronicsModel.from_scene(desc, detector_index)
        p = model.params
        t = p.exposure_ms * 1e-3 if p.exposure_ms is not None else DEFAULT_INTEGRATION_S
        epj = model.electrons_per_joule
        return cls(epj, t, p.dark_current_e_per_s, p.read_noise_e, full_scale_w * t * epj,
                   p.adc_bits, model.illumination_threshold)

    # ------------------------------------------------------------------ derived constants
    @property
    def top_dn(self) -> int:
        return 2**self.bits - 1

    @property
    def lsb_e(self) -> float:
        """Charge of one ADC step (e-)."""
        return self.full_scale_e / self.top_dn

    @property
    def feedback_ohm(self) -> float:
        """R_f = V_ref / I_fs (Ω), the TIA gain that puts the full-scale current at V_ref."""
        i_fs = self.full_scale_e * E_CHARGE_C / self.integration_s
        return self.adc_reference_v / i_fs

    @property
    def thermal_noise_e(self) -> float:
        """Johnson noise of R_f over the averaging time (e- rms): sqrt(2 k T_K T / R_f) / e."""
        return math.sqrt(2.0 * K_BOLTZMANN_J_K * self.temperature_k * self.integration_s
                         / self.feedback_ohm) / E_CHARGE_C

    # ------------------------------------------------------------------ models
    def mean_electrons(self, power_w: np.ndarray) -> np.ndarray:
        """Expected charge per element over T (e-), photo and dark."""
        return (np.clip(np.asarray(power_w, dtype=float), 0.0, None) * self.integration_s
                * self.electrons_per_joule + self.dark_e_per_s * self.integration_s)

    def noise_electrons(self, power_w: np.ndarray) -> np.ndarray:
        """Physical temporal noise per element (e- rms): shot, TIA thermal, read, and the
        ADC's own noise and quantisation (q²/12) referred to the input."""
        lam = self.mean_electrons(power_w)
        adc = self.lsb_e**2 * (self.adc_noise_lsb**2 + 1.0 / 12.0)
        return np.sqrt(lam + self.thermal_noise_e**2 + self.read_noise_e**2 + adc)

    def noise_w(self, power_w: np.ndarray) -> np.ndarray:
        """:meth:`noise_electrons` expressed as an element power (W rms)."""
        return self.noise_electrons(power_w) / (self.integration_s * self.electrons_per_joule)

    def expected_dn(self, power_w: np.ndarray) -> np.ndarray:
        """Noise-free counts (float, unrounded, clipped to the range)."""
        return np.clip(self.mean_electrons(power_w) / self.lsb_e, 0.0, self.top_dn)

    def read(self, power_w: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """Noisy DN (..., 4) of element powers (..., 4) in W, and lit flags (...).

        The charge is Gaussian, N(n̄, n̄ + σ_th² + σ_read²): the Poisson limit at n̄ ~ 1e11 e-.
        """
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), 11]))
        lam = self.mean_electrons(power_w)
        sigma = np.sqrt(lam + self.thermal_noise_e**2 + self.read_noise_e**2)
        n = lam + sigma * rng.standard_normal(lam.shape)
        counts = n / self.lsb_e + self.adc_noise_lsb * rng.standard_normal(lam.shape)
        dn = np.clip(np.round(counts), 0.0, self.top_dn)
        return dn, dn.sum(axis=-1) >= self.threshold * self.top_dn
