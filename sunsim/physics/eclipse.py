"""Eclipses: the Sun's limb-darkened disk behind the Earth's disk (docs/orbits.md §1–§3).

Seen from the spacecraft the Sun is a disk of angular radius ``R_s = asin(R_sun / r_sun)`` and
the Earth one of angular radius ``R_o = asin(R / (R + H))``, their centres ``d`` apart on the
sky. An **occulter** is that second disk as an explicit input (direction and angular radius) that
every source can read: the Sun's quadrature and sampling drop what it hides, and the tracer
drops the rays whose direction falls inside it.

Geometry, exact on the sphere. A point of the solar disk at angular distance ``ρ`` from the
Sun's centre and position angle ``φ`` from the direction towards the occulter's centre lies at
angular distance ``δ`` from that centre with ``cos δ = cos ρ cos d + sin ρ sin d cos φ``; it is
hidden when ``δ < R_o``. On the ring of radius ``ρ`` the hidden arc is therefore ``|φ| < ψ(ρ)``,

    cos ψ(ρ) = (cos R_o − cos ρ cos d) / (sin ρ sin d)        (clipped to [−1, 1])

and the visible fraction of the Sun's flux, with the limb-darkening law ``I(μ)``,
``μ = sqrt(1 − (ρ/R_s)²)`` (sunsim.physics.sun), is

    F = ∫₀^{R_s} I(μ) (1 − ψ(ρ)/π) ρ dρ  /  ∫₀^{R_s} I(μ) ρ dρ.

``ρ dρ = −R_s² μ dμ`` removes the limb's square root; ``ψ`` has square-root kinks where a ring
touches the occulter's edge (``ρ = |d − R_o|`` and ``ρ = d + R_o``), so the μ integral is split
there and each piece taken by Gauss–Legendre (relative error below 1e-6 at the default order).
Because the Earth's disk is huge beside the Sun's, its limb is nearly a straight edge across
the Sun, and ``F`` tends to the line-spread CDF ``SunModel.lsf_cdf(d − R_o)``.

Shadow states: **sunlit** (F = 1), **penumbra** (0 < F < 1), **umbra** (F = 0). Angles in rad,
distances in km.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sunsim.constants import EARTH_RADIUS_KM, SUN_RADIUS_KM
from sunsim.physics.limb import limb_terms

#: Shadow-state codes (the dataset's ``shadow`` flag values).
SUNLIT, PENUMBRA, UMBRA = 0, 1, 2
SHADOW_MEANINGS = "sunlit penumbra umbra"
GAUSS_ORDER = 64


@dataclass(frozen=True)
class Occulter:
    """A dark disk on the sky in front of the Sun: unit ``direction`` (any frame, the one of
    the sun vector it is used with) and ``angular_radius_rad``."""

    direction: tuple[float, float, float]
    angular_radius_rad: float

    def __post_init__(self) -> None:
        v = np.asarray(self.direction, dtype=float)
        norm = float(np.linalg.norm(v))
        if v.shape != (3,) or not norm > 0.0:
            raise ValueError("occulter direction must be a non-zero 3-vector")
        if not 0.0 <= self.angular_radius_rad <= math.pi:
            raise ValueError("occulter angular radius must lie in [0, π] rad")
        object.__setattr__(self, "direction", tuple(float(c) for c in v / norm))
        object.__setattr__(self, "angular_radius_rad", float(self.angular_radius_rad))

    @classmethod
    def of_earth(cls, nadir: np.ndarray, altitude_km: float,
                 radius_km: float = EARTH_RADIUS_KM) -> Occulter:
        """The Earth seen from altitude ``altitude_km`` along unit ``nadir``: radius
        asin(R/(R+H))."""
        return cls(tuple(np.asarray(nadir, dtype=float)),
                   math.asin(radius_km / (radius_km + altitude_km)))

    @property
    def cos_radius(self) -> float:
        return math.cos(self.angular_radius_rad)

    def separation_rad(self, direction: np.ndarray) -> np.ndarray:
        """Angle (rad) between the occulter's centre and unit vector(s) ``direction``."""
        d = np.asarray(direction, dtype=float)
        cross = np.linalg.norm(np.cross(d, self.direction), axis=-1)
        return np.arctan2(cross, d @ np.asarray(self.direction))


def hidden_arc_half_angle(rho_rad: np.ndarray, separation_rad: np.ndarray,
                          occulter_radius_rad: np.ndarray) -> np.ndarray:
    """Half-angle ψ (rad, 0..π) of the arc of the ring of radius ``rho_rad`` about the Sun's
    centre that lies inside the occulter (centre ``separation_rad`` away): see the module."""
    rho, d, r_o = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                        for v in (rho_rad, separation_rad, occulter_radius_rad)))
    den = np.sin(rho) * np.sin(d)
    num = np.cos(r_o) - np.cos(rho) * np.cos(d)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.where(den > 0.0, num / np.where(den > 0.0, den, 1.0),
                     np.where(num <= 0.0, -np.inf, np.inf))
    # The ring's centre itself (ρ = 0 or d = 0): all of it hidden or none.
    c = np.where((den == 0.0) & (num == 0.0), 1.0, c)
    return np.arccos(np.clip(c, -1.0, 1.0))


def visible_fraction(sun_radius_rad: np.ndarray, occulter_radius_rad: np.ndarray,
                     separation_rad: np.ndarray, law: str = "linear",
                     coefficients: tuple[float, ...] = (0.6,), order: int = GAUSS_ORDER
                     ) -> np.ndarray:
    """Limb-darkened fraction (0..1) of the Sun's flux not hidden by the occulter; arrays
    broadcast. ``law``/``coefficients`` as :class:`~sunsim.physics.sun.SunModel`."""
    t, p = limb_terms(law, tuple(coefficients))
    r_s, r_o, d = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                        for v in (sun_radius_rad, occulter_radius_rad,
                                                  separation_rad)))
    if np.all((d >= r_o + r_s) | (d <= r_o - r_s)):  # clear of the limb, or wholly behind it
        return np.where(d >= r_o + r_s, 1.0, 0.0)
    # μ at the rings where ψ has kinks, sorted into the pieces [0, m1], [m1, m2], [m2, 1].
    safe_rs = np.where(r_s > 0.0, r_s, 1.0)
    kinks = np.stack([np.abs(d - r_o), d + r_o], axis=-1) / safe_rs[..., None]
    m = np.sqrt(1.0 - np.clip(kinks, 0.0, 1.0) ** 2)
    edges = np.concatenate([np.zeros((*d.shape, 1)), np.sort(m, axis=-1),
                            np.ones((*d.shape, 1))], axis=-1)
    x, w = np.polynomial.legendre.leggauss(order)
    lo, hi = edges[..., :-1, None], edges[..., 1:, None]
    mu = lo + (hi - lo) * 0.5 * (x + 1.0)
    wq = (hi - lo) * 0.5 * w
    intensity = np.sum(t * np.power(mu[..., None], p), axis=-1)
    rho = r_s[..., None, None] * np.sqrt(1.0 - mu**2)
    psi = hidden_arc_half_angle(rho, d[..., None, None], r_o[..., None, None])
    flux = np.sum(wq * intensity * mu * (1.0 - psi / math.pi), axis=(-2, -1))
    full = float(np.sum(t / (p + 2.0)))  # ∫₀¹ I(μ) μ dμ
    out = np.clip(flux / full, 0.0, 1.0)
    out = np.where(d >= r_o + r_s, 1.0, out)
    return np.where(d <= r_o - r_s, 0.0, out)


def shadow_state(fraction: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Shadow codes (SUNLIT, PENUMBRA, UMBRA) of visible fractions."""
    f = np.asarray(fraction, dtype=float)
    return np.where(f >= 1.0 - tol, SUNLIT, np.where(f <= tol, UMBRA, PENUMBRA)).astype(np.int8)


@dataclass(frozen=True)
class SunGeometry:
    """The Sun and the Earth seen from positions ``r_km`` (N, 3) (inertial frame).

    ``sun_unit`` (N, 3) towards the Sun's centre, ``sun_distance_km`` (N,), ``earth_unit`` (N, 3)
    the nadir, ``sun_radius_rad`` and ``earth_radius_rad`` (N,) the angular radii,
    ``separation_rad`` (N,) the angle between the two centres.
    """

    sun_unit: np.ndarray
    sun_distance_km: np.ndarray
    earth_unit: np.ndarray
    sun_radius_rad: np.ndarray
    earth_radius_rad: np.ndarray
    separation_rad: np.ndarray

    @classmethod
    def from_positions(cls, r_km: np.ndarray, sun_geocentric_km: np.ndarray,
                       earth_radius_km: float = EARTH_RADIUS_KM,
                       sun_radius_km: float = SUN_RADIUS_KM) -> SunGeometry:
        """From spacecraft and Sun positions relative to the Earth's centre (km, (N, 3))."""
        r = np.asarray(r_km, dtype=float)
        to_sun = np.asarray(sun_geocentric_km, dtype=float) - r
        dist = np.linalg.norm(to_sun, axis=-1)
        s = to_sun / dist[..., None]
        rn = np.linalg.norm(r, axis=-1)
        n = -r / rn[..., None]
        sep = np.arctan2(np.linalg.norm(np.cross(s, n), axis=-1), np.sum(s * n, axis=-1))
        return cls(s, dist, n, np.arcsin(sun_radius_km / dist),
                   np.arcsin(np.clip(earth_radius_km / rn, 0.0, 1.0)), sep)

    def visible_fraction(self, law: str = "linear",
                         coefficients: tuple[float, ...] = (0.6,)) -> np.ndarray:
        return visible_fraction(self.sun_radius_rad, self.earth_radius_rad,
                                self.separation_rad, law, coefficients)


# ---------------------------------------------------------------------- closed forms (circular)
def cylindrical_eclipse_fraction(altitude_km: float, beta_rad: float = 0.0,
                                 radius_km: float = EARTH_RADIUS_KM) -> float:
    """Fraction of a circular orbit in the cylindrical shadow (docs/orbits.md §1):
    ``(1/π) acos( sqrt(H² + 2RH) / ((R + H) cos β) )`` for |β| < ρ, 0 beyond; at β = 0 it is
    ``asin(R/(R + H))/π``."""
    rho = math.asin(radius_km / (radius_km + altitude_km))
    if abs(beta_rad) >= rho:
        return 0.0
    h = altitude_km
    return math.acos(math.sqrt(h * h + 2.0 * radius_km * h)
                     / ((radius_km + h) * math.cos(beta_rad))) / math.pi


def penumbra_duration_s(altitude_km: float, period_s: float, sun_radius_rad: float,
                        beta_rad: float = 0.0, radius_km: float = EARTH_RADIUS_KM) -> float:
    """Duration (s) of one penumbra crossing of a circular orbit (docs/orbits.md §2).

    With the Sun at infinity and ``β`` out of the orbit plane, the Sun–nadir separation obeys
    ``cos d = cos β cos θ`` along the orbit (θ the in-plane angle from the anti-sun point), and
    the penumbra is ``ρ − R_s < d < ρ + R_s``: it lasts ``(θ_out − θ_in)/ω`` with
    ``cos θ_out,in = cos(ρ ± R_s)/cos β`` and ω = 2π/period (``2 R_s/ω`` at β = 0). NaN when the
    orbit never reaches the umbra (|β| ≥ ρ − R_s).
    """
    rho = math.asin(radius_km / (radius_km + altitude_km))
    cb = math.cos(beta_rad)
    c_in, c_out = math.cos(rho - sun_radius_rad) / cb, math.cos(rho + sun_radius_rad) / cb
    if c_in >= 1.0:
        return math.nan
    omega = 2.0 * math.pi / period_s
    return (math.acos(c_out) - math.acos(c_in)) / omega
