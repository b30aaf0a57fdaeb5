"""A 2-D lateral-effect photodiode (position-sensitive detector, PSD): the light's power on the
active area → the four electrode currents → DN, and the electrode currents → the light's
position (SPEC §12, docs/psd.md).

**Electrode currents: a resistor network.** The resistive layer is a square sheet of side L,
modelled as an n × n grid of nodes at the bin centres of the rendered detector grid, each joined
to its four neighbours by one unit conductance (a uniform sheet: a square cell has the same
resistance whatever its size). The electrodes sit at the layer's edges, held at virtual ground
by their transimpedance amplifiers. Photocurrent generated at node i divides between the
electrodes; by reciprocity the share collected by electrode e is φ_e(i), the solution of the
network's Laplace equation with electrode e at potential 1 and the others at 0 (the shares of
every node sum to 1 per resistive layer). The four solutions share one sparse LU factorisation
(scipy.sparse). Electrode currents: I_e = Σ_i R·P_i·φ_e(i) + I_dark·mean_i φ_e(i) (the dark
current is generated uniformly over the area).

Layouts (electrodes X1, X2, Y1, Y2):

- ``duo-lateral``: two layers, one with bar electrodes X1, X2 on the −x and +x edges, the other
  with Y1, Y2 on the −y and +y edges; each layer collects the whole photocurrent. The share of
  X2 at x is exactly (x + L/2)/L (a uniform 1-D divider), so
  x = (L/2)·(I_X2 − I_X1)/(I_X1 + I_X2) is exactly linear.
- ``tetra-lateral``: one layer with all four bars on its edges. The same ratio per axis is then
  distorted away from the axes: the pincushion of SPEC §12.
- ``pincushion`` (Hamamatsu's "improved tetra-lateral" type): point electrodes at the corners
  (X1 at (−,−), X2 at (+,+), Y1 at (+,−), Y2 at (−,+)) joined by a low-resistance border strip
  of conductance λ = σ_strip·w_strip/(σ_sheet·L) relative to the sheet (``border_ratio``; a
  strip link of the n-node grid then has λ·n times a sheet link's conductance, so the model
  does not depend on the grid), read with the manufacturer's
  conversion formula (Hamamatsu, *PSD (position sensitive detectors)* technical information /
  Opto-semiconductor handbook ch. "PSD", position conversion formula of the improved
  tetra-lateral type, as stated in SPEC §12 and the issue; not re-checked against the PDF here):

      x = (L/2)·((I_X2 + I_Y1) − (I_X1 + I_Y2))/ΣI,   y = (L/2)·((I_X2 + I_Y2) − (I_X1 + I_Y1))/ΣI.

Each formula's ratio c ∈ [−1, 1] has a slope dc/d(2x/L) at the centre that is 1 only for the
duo-lateral layer (:attr:`ElectrodeNetwork.gain`): :meth:`ElectrodeNetwork.position_mm` divides
it out, as a bare-detector scan with a laser spot would.

**Noise** per electrode over the bandwidth B = 1/(2T) of an integration time T (A²):

    shot         2·q·I_e·B                      (photo and dark current; partitioned Poisson
                                                 streams are independent)
    Johnson      4·k·T_K·B/R_ie                 (the interelectrode resistance)
    amplifier    (e_n/R_ie)²·B                  (the op-amp's input voltage noise across R_ie)
    ADC          I_lsb²·(σ_ADC² + 1/12)          (transition noise and quantisation)

with the terms independent between electrodes. The position σ of a ratio c = D/S,
D = Σ a_e I_e, S = Σ I_e, is σ_x = (L/2)/(g·S)·sqrt(Σ_e (a_e − c)²·σ_e²) (first order);
at the centre (c = 0, four electrodes of equal σ) it is (L/2)·i_n/(g·I_total), i_n² = Σ σ_e²,
the form of SPEC §12. :func:`position_sigma_mm` is that closed form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from sunsim.constants import E_CHARGE_C, K_BOLTZMANN_J_K

#: The electrodes, in the order of every (…, 4) array.
ELECTRODES = ("X1", "X2", "Y1", "Y2")
Layout = Literal["duo-lateral", "tetra-lateral", "pincushion"]
LAYOUTS: tuple[str, ...] = ("duo-lateral", "tetra-lateral", "pincushion")
#: Conductance from an edge node to its bar electrode: half a cell (the bar lies on the edge).
_BAR_G = 2.0
#: Conductance of a corner electrode's contact (a metal pad: a near short).
_PAD_G = 1.0e3


@dataclass(frozen=True)
class ElectrodeNetwork:
    """The electrode shares of a square resistive layer on an n × n node grid.

    ``shares`` (4, n, n): the fraction of the photocurrent generated at each node collected by
    X1, X2, Y1, Y2 (row 0 at −y, column 0 at −x). ``side_mm``: L. ``border_ratio``: λ of the
    pin-cushion layout's border strip. ``gain``: dc/d(2x/L) of the layout's position formula at
    the centre.
    """

    layout: str
    n: int
    side_mm: float
    border_ratio: float
    shares: np.ndarray = field(repr=False)
    gain: float = 1.0

    @classmethod
    def build(cls, layout: str, n: int, side_mm: float, border_ratio: float = 1.5
              ) -> ElectrodeNetwork:
        if layout not in LAYOUTS:
            raise ValueError(f"unknown PSD layout '{layout}'; layouts: {', '.join(LAYOUTS)}")
        shares = _shares(layout, int(n), float(border_ratio))
        net = cls(layout, int(n), float(side_mm), float(border_ratio), shares)
        return cls(layout, net.n, net.side_mm, net.border_ratio, shares, _centre_gain(net))

    @property
    def node_mm(self) -> np.ndarray:
        """Node (bin centre) coordinates along one axis (mm)."""
        return ((np.arange(self.n) + 0.5) / self.n - 0.5) * self.side_mm

    def currents(self, bin_current_a: np.ndarray, dark_a: float = 0.0) -> np.ndarray:
        """Electrode currents (…, 4) in A from photocurrents per bin (…, n, n) in A."""
        i = np.einsum("...rc,erc->...e", np.asarray(bin_current_a, float), self.shares)
        return i + dark_a * self.shares.mean(axis=(1, 2))

    def point_currents(self, x_mm: np.ndarray, y_mm: np.ndarray, current_a: float = 1.0
                       ) -> np.ndarray:
        """Electrode currents (…, 4) of point lights at (x, y) (bilinear between nodes)."""
        g = self.node_mm
        fx = np.clip(np.interp(x_mm, g, np.arange(self.n)), 0, self.n - 1)
        fy = np.clip(np.interp(y_mm, g, np.arange(self.n)), 0, self.n - 1)
        i0, j0 = np.minimum(fy.astype(int), self.n - 2), np.minimum(fx.astype(int), self.n - 2)
        ty, tx = fy - i0, fx - j0
        s = self.shares
        out = (s[:, i0, j0] * (1 - ty) * (1 - tx) + s[:, i0, j0 + 1] * (1 - ty) * tx
               + s[:, i0 + 1, j0] * ty * (1 - tx) + s[:, i0 + 1, j0 + 1] * ty * tx)
        return current_a * np.moveaxis(out, 0, -1)

    def coefficients(self) -> np.ndarray:
        """(2, 4) signs a_e of the numerators D_x, D_y of the layout's formula."""
        if self.layout == "pincushion":
            return np.array([[-1.0, 1.0, 1.0, -1.0], [-1.0, 1.0, -1.0, 1.0]])
        return np.array([[-1.0, 1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 1.0]])

    def denominators(self) -> np.ndarray:
        """(2, 4) weights of the denominators S_x, S_y (ones on the electrodes summed)."""
        return np.abs(self.coefficients()) if self.layout != "pincushion" else np.ones((2, 4))

    def ratios(self, currents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The formula's ratios (c_x, c_y) of electrode currents (…, 4); NaN where ΣI ≤ 0."""
        i = np.asarray(currents, float)
        num, den = i @ self.coefficients().T, i @ self.denominators().T
        with np.errstate(divide="ignore", invalid="ignore"):
            c = np.where(den > 0, num / den, np.nan)
        return c[..., 0], c[..., 1]

    def position_mm(self, currents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) in mm: (L/2)·c/gain, the manufacturer's formula with the centre gain out."""
        cx, cy = self.ratios(currents)
        k = self.side_mm / 2.0 / self.gain
        return k * cx, k * cy


def _centre_gain(net: ElectrodeNetwork) -> float:
    """dc_x/d(2x/L) at the centre, from point lights one node either side."""
    h = net.side_mm / net.n
    cx, _ = net.ratios(net.point_currents(np.array([-h, h]), np.zeros(2)))
    return float((cx[1] - cx[0]) / (2.0 * h / (net.side_mm / 2.0)))


@lru_cache(maxsize=8)
def _shares_cached(layout: str, n: int, border_ratio: float) -> np.ndarray:
    idx = np.arange(n * n).reshape(n, n)
    if layout == "duo-lateral":
        x_layer = _solve(n, border_ratio=0.0, electrodes=[
            [(int(k), _BAR_G) for k in idx[:, 0]], [(int(k), _BAR_G) for k in idx[:, -1]]])
        y_layer = _solve(n, border_ratio=0.0, electrodes=[
            [(int(k), _BAR_G) for k in idx[0, :]], [(int(k), _BAR_G) for k in idx[-1, :]]])
        return np.concatenate([x_layer, y_layer])
    if layout == "tetra-lateral":
        return _solve(n, border_ratio=0.0, electrodes=[
            [(int(k), _BAR_G) for k in idx[:, 0]], [(int(k), _BAR_G) for k in idx[:, -1]],
            [(int(k), _BAR_G) for k in idx[0, :]], [(int(k), _BAR_G) for k in idx[-1, :]]])
    corners = (idx[0, 0], idx[-1, -1], idx[0, -1], idx[-1, 0])  # X1 X2 Y1 Y2
    return _solve(n, border_ratio=border_ratio * n,
                  electrodes=[[(int(k), _PAD_G)] for k in corners])


def _shares(layout: str, n: int, border_ratio: float) -> np.ndarray:
    out = _shares_cached(layout, n, border_ratio)
    out.setflags(write=False)
    return out


def _solve(n: int, border_ratio: float, electrodes: list[list[tuple[int, float]]]
           ) -> np.ndarray:
    """φ_e (len(electrodes), n, n): the node potentials with electrode e at 1, the rest at 0."""
    idx = np.arange(n * n).reshape(n, n)
    a, b, g = [], [], []
    for (u, v), edge_rows in (((idx[:, :-1], idx[:, 1:]), (0, n - 1)),
                              ((idx[:-1, :], idx[1:, :]), None)):
        cond = np.ones(u.shape)
        if border_ratio:
            if edge_rows is not None:  # horizontal links on the bottom and top rows
                cond[[0, -1], :] += border_ratio
            else:  # vertical links on the first and last columns
                cond[:, [0, -1]] += border_ratio
        a.append(u.ravel())
        b.append(v.ravel())
        g.append(cond.ravel())
    a, b, g = np.concatenate(a), np.concatenate(b), np.concatenate(g)
    m = n * n
    lap = sp.coo_matrix((np.concatenate([g, g, -g, -g]),
                         (np.concatenate([a, b, a, b]), np.concatenate([a, b, b, a]))),
                        shape=(m, m)).tocsc()
    ground = np.zeros(m)
    rhs = np.zeros((m, len(electrodes)))
    for e, contacts in enumerate(electrodes):
        for node, gc in contacts:
            ground[node] += gc
            rhs[node, e] += gc
    lu = spl.splu((lap + sp.diags(ground)).tocsc())
    phi = lu.solve(rhs)
    return np.moveaxis(phi, -1, 0).reshape(len(electrodes), n, n)


# ---------------------------------------------------------------------- the electronics
@dataclass(frozen=True)
class PSDElectronics:
    """Four transimpedance channels and an ADC (SI units).

    ``responsivity_a_w`` (A/W, over the scene's band), ``dark_current_a`` (A, whole device),
    ``interelectrode_ohm`` R_ie (Ω), ``voltage_noise_v_rthz`` e_n (V/√Hz), ``temperature_k``
    (K), ``integration_s`` T (s; B = 1/(2T)), ``full_scale_a`` (A per electrode at the ADC's
    full scale), ``bits``, ``adc_noise_lsb`` (LSB rms), ``threshold`` (lit when ΣDN reaches this
    fraction of one channel's range).
    """

    responsivity_a_w: float
    dark_current_a: float
    interelectrode_ohm: float
    voltage_noise_v_rthz: float
    temperature_k: float
    integration_s: float
    full_scale_a: float
    bits: int
    adc_noise_lsb: float = 0.5
    threshold: float = 0.05

    @property
    def bandwidth_hz(self) -> float:
        return 0.5 / self.integration_s

    @property
    def top_dn(self) -> int:
        return 2**self.bits - 1

    @property
    def lsb_a(self) -> float:
        return self.full_scale_a / self.top_dn

    def noise_terms_a2(self, current_a: np.ndarray) -> dict[str, np.ndarray]:
        """The variance (A²) of each noise term per electrode of mean currents (…, 4)."""
        b = self.bandwidth_hz
        i = np.clip(np.asarray(current_a, float), 0.0, None)
        flat = np.ones_like(i)
        return {
            "shot": 2.0 * E_CHARGE_C * i * b,
            "johnson": flat * 4.0 * K_BOLTZMANN_J_K * self.temperature_k * b
            / self.interelectrode_ohm,
            "amplifier": flat * (self.voltage_noise_v_rthz / self.interelectrode_ohm) ** 2 * b,
            "adc": flat * self.lsb_a**2 * (self.adc_noise_lsb**2 + 1.0 / 12.0),
        }

    def noise_a(self, current_a: np.ndarray) -> np.ndarray:
        """Total noise σ (A rms) per electrode, every term."""
        return np.sqrt(sum(self.noise_terms_a2(current_a).values()))

    def expected_dn(self, current_a: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(current_a, float) / self.lsb_a, 0.0, self.top_dn)

    def read(self, current_a: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """Noisy DN (…, 4) of mean electrode currents (…, 4), and lit flags (…)."""
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), 21]))
        i = np.asarray(current_a, float)
        terms = self.noise_terms_a2(i)
        analogue = np.sqrt(terms["shot"] + terms["johnson"] + terms["amplifier"])
        noisy = i + analogue * rng.standard_normal(i.shape)
        counts = noisy / self.lsb_a + self.adc_noise_lsb * rng.standard_normal(i.shape)
        dn = np.clip(np.round(counts), 0.0, self.top_dn)
        return dn, dn.sum(axis=-1) >= self.threshold * self.top_dn


def position_sigma_mm(net: ElectrodeNetwork, chain: PSDElectronics, current_a: np.ndarray
                      ) -> np.ndarray:
    """Closed-form position σ (…, 2) in mm of mean electrode currents (…, 4): first-order
    propagation of every electrode's noise through the layout's formula (module docstring)."""
    i = np.asarray(current_a, float)
    var = chain.noise_a(i) ** 2
    num, den = i @ net.coefficients().T, i @ net.denominators().T  # (…, 2)
    c = num / den
    out = []
    for ax in range(2):
        a, w = net.coefficients()[ax], net.denominators()[ax]
        deriv = (a - c[..., ax, None] * w) / den[..., ax, None]
        out.append(net.side_mm / 2.0 / net.gain * np.sqrt(np.sum(deriv**2 * var, axis=-1)))
    return np.stack(out, axis=-1)


def centre_sigma_mm(net: ElectrodeNetwork, chain: PSDElectronics, total_a: float) -> float:
    """SPEC §12's form at the centre of a single-layer PSD: (L/2)·i_n/(g·I_total), where i_n²
    sums the four electrodes' noise at I_total/4 each (plus the dark current's share)."""
    per = total_a / 4.0 + chain.dark_current_a / 4.0
    i_n = math.sqrt(4.0 * float(chain.noise_a(np.array(per)) ** 2))
    return net.side_mm / 2.0 * i_n / (net.gain * (total_a + chain.dark_current_a))
