"""CF attributes every sunsim dataset shares: the conventions, the global attributes, the units
vocabulary and the form of a variable's, a flag's and a dataset's metadata (after Eradiate's
``cfconventions.py``).

Each dataset keeps its own table of variables beside the code that makes it (``long_name``,
``units``, ``definition`` per name: :data:`sunsim.plots.accuracy.VARIABLES`,
:data:`sunsim.experiments.study_metadata.VARIABLES`, ...); this module gives those tables their
form (:func:`variable_attrs`, :func:`flag_attrs`, :func:`describe`) and their words
(:data:`UNITS`), and every dataset its global attributes (:func:`global_attrs`).

**Units** follow UDUNITS, as CF-1.10 asks:

- ``degree`` for every angle (never ``deg``; a variable's *name* may still end in ``_deg``),
  ``degree_north``/``degree_east`` for latitude and longitude, ``arcminute`` for a filter wedge;
- ``1`` for a pure number: ratios, fractions, unit vectors, indices, and pixel positions.
  UDUNITS has no pixel, so a position in pixels has units ``1`` and says "in pixels" (or "pixel
  index") in its ``long_name``;
- ``count`` for ADC digital numbers (DN);
- SI and its prefixes otherwise: ``W``, ``W m-2``, ``mm``, ``um``, ``km``, ``km s-1``, ``ms``,
  ``s``, ``sr``, ...
- a variable of strings (names, keys) has no ``units``; a flag (``flag_values`` and
  ``flag_meanings``, :func:`flag_attrs`) has none either.

This module imports nothing of sunsim's and never Mitsuba: the versions are read from the
installed packages' metadata.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from functools import cache
from importlib.metadata import PackageNotFoundError, version
from typing import Any

import numpy as np

#: The CF version every dataset follows.
CONVENTIONS = "CF-1.10"

DEGREE = "degree"
DIMENSIONLESS = "1"
COUNT = "count"

#: The units vocabulary: every ``units`` a sunsim dataset writes, with what it is.
UNITS: dict[str, str] = {
    "degree": "plane angle (never 'deg')",
    "degree_north": "latitude",
    "degree_east": "longitude",
    "arcminute": "plane angle, 1/60 degree",
    "1": "pure number: ratio, fraction, unit-vector component, index, position in pixels",
    "count": "ADC digital number (DN)",
    "W": "power",
    "W m-2": "irradiance",
    "degree m2 W-1": "angle per unit irradiance",
    "nm": "length", "um": "length", "mm": "length", "m": "length", "km": "length",
    "au": "length (astronomical unit)",
    "km s-1": "speed",
    "s": "time", "ms": "time",
    "sr": "solid angle",
    "K": "temperature", "degC": "temperature",
}

#: The unit of a value by the end of its name, where nothing else gives one (scene fields,
#: tolerance draws); the first match wins.
SUFFIX_UNITS = (("_deg", "degree"), ("_arcmin", "arcminute"), ("_mm", "mm"), ("_um", "um"),
                ("_nm", "nm"), ("_km", "km"), ("_au", "au"), ("_w_m2", "W m-2"), ("_ms", "ms"),
                ("_s", "s"), ("_c", "degC"), ("_k", "K"), ("_e", "1"), ("_dn", "count"),
                ("_px", "1"), ("_w", "W"))

#: The packages whose versions every dataset records.
PACKAGES = ("sunsim", "mitsuba", "drjit", "numpy", "xarray")


def suffix_units(name: str) -> str | None:
    """The unit a name's suffix says (``mask_height_mm`` → ``mm``), None if none does."""
    for suffix, units in SUFFIX_UNITS:
        if name.endswith(suffix):
            return units
    return None


@cache
def versions() -> dict[str, str]:
    """The installed versions of :data:`PACKAGES` (``"unknown"`` where one is not installed),
    from the package metadata: nothing is imported."""
    out = {}
    for package in PACKAGES:
        try:
            out[package] = version(package)
        except PackageNotFoundError:
            out[package] = "unknown"
    return out


def global_attrs(**extra: Any) -> dict[str, Any]:
    """The global attributes every dataset carries, then ``extra`` (which may override
    ``source`` and ``history``, not ``Conventions`` or ``versions``).

    ``Conventions``: :data:`CONVENTIONS`; ``source``: ``sunsim <version>``; ``history``: what
    made it (no time stamp: the same seed and settings give bitwise-identical files);
    ``versions``: :func:`versions` as JSON.
    """
    made = versions()
    out = {"Conventions": CONVENTIONS, "source": f"sunsim {made['sunsim']}",
           "history": f"created by sunsim {made['sunsim']}"}
    out.update(extra)
    out.update({"Conventions": CONVENTIONS, "versions": json.dumps(made, sort_keys=True)})
    return out


def check_units(units: str) -> str:
    """``units`` if it is in the vocabulary; ValueError otherwise."""
    if units not in UNITS:
        raise ValueError(f"units {units!r} are not in sunsim.cf.UNITS")
    return units


def variable_attrs(long_name: str, units: str | None, definition: str | None = None,
                   **extra: Any) -> dict[str, Any]:
    """``long_name``, ``units`` (checked against :data:`UNITS`; None or ``""``: none, for
    strings) and ``definition`` of one variable, then ``extra``."""
    out: dict[str, Any] = {"long_name": long_name}
    if units:
        out["units"] = check_units(units)
    if definition:
        out["definition"] = definition
    out.update(extra)
    return out


def flag_attrs(values: Sequence[int], meanings: Sequence[str], long_name: str,
               **extra: Any) -> dict[str, Any]:
    """CF attributes of an int8 flag: ``flag_values``, ``flag_meanings`` (one word per value,
    ``_`` for spaces) and ``long_name``, then ``extra``; no ``units``."""
    words = [str(m).strip().replace(" ", "_") for m in meanings]
    if len(words) != len(values) or not all(words):
        raise ValueError(f"{len(values)} flag values need as many meanings, got {meanings!r}")
    return {"long_name": long_name, "flag_values": np.asarray(values, dtype=np.int8),
            "flag_meanings": " ".join(words), **extra}


#: A yes/no flag: 0 false, 1 true (``long_name`` to be given).
BOOLEAN_FLAG = {"flag_values": np.array([0, 1], np.int8), "flag_meanings": "false true"}


def boolean_flag(long_name: str, **extra: Any) -> dict[str, Any]:
    """CF attributes of an int8 yes/no flag."""
    return flag_attrs([0, 1], ["false", "true"], long_name, **extra)


def is_flag(attrs: Mapping[str, Any]) -> bool:
    return "flag_values" in attrs or "flag_meanings" in attrs


def describe(ds, table: Mapping[str, tuple[str, str | None, str | None]]):
    """``ds`` (a copy) with ``long_name``, ``units`` and ``definition`` from ``table`` (name →
    (long_name, units, definition)) on every variable and coordinate it names; attributes
    already set are kept, and a flag gets no units."""
    ds = ds.copy()
    for name in [*ds.data_vars, *ds.coords]:
        if name not in table:
            continue
        long_name, units, definition = table[name]
        var = ds[name]
        new = variable_attrs(long_name, None if is_flag(var.attrs) else units, definition)
        var.attrs = {**new, **var.attrs}
    return ds


def problems(ds, vocabulary: Iterable[str] | None = None) -> list[str]:
    """What keeps ``ds`` from following this module, one line each (empty: none).

    Checks ``Conventions`` and ``versions``; ``long_name`` on every data variable and
    coordinate; ``units`` from the vocabulary on every numeric one that is not a flag or a
    time; ``flag_values`` with as many ``flag_meanings`` on every flag; a coordinate
    variable for every dimension.
    """
    vocab = set(UNITS if vocabulary is None else vocabulary)
    out = []
    if ds.attrs.get("Conventions") != CONVENTIONS:
        out.append(f"Conventions is {ds.attrs.get('Conventions')!r}, not {CONVENTIONS!r}")
    if "versions" not in ds.attrs:
        out.append("no versions attribute")
    if "units" in ds.attrs:
        out.append("a global attribute named units")
    for dim in ds.dims:
        if dim not in ds.coords:
            out.append(f"dimension {dim!r} has no coordinate")
    for name in [*ds.data_vars, *ds.coords]:
        var = ds[name]
        attrs = var.attrs
        if not attrs.get("long_name"):
            out.append(f"{name}: no long_name")
        if is_flag(attrs):
            values = np.atleast_1d(attrs.get("flag_values", []))
            meanings = str(attrs.get("flag_meanings", "")).split()
            if len(values) == 0 or len(meanings) != len(values):
                out.append(f"{name}: {len(values)} flag_values, {len(meanings)} flag_meanings")
            if "units" in attrs:
                out.append(f"{name}: a flag with units")
            continue
        kind = var.dtype.kind
        if kind in {"M", "m"}:
            continue  # a time: its units live in the encoding
        if kind in "biuf":
            units = attrs.get("units")
            if units is None:
                out.append(f"{name}: no units")
            elif units not in vocab:
                out.append(f"{name}: units {units!r} not in the vocabulary")
        elif "units" in attrs:
            out.append(f"{name}: units on a variable of strings")
    return out
