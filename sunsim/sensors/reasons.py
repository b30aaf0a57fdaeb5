"""Why a frame returned no angle: one reason code per frame, shared by every kind and dataset
(docs/accuracy.md §6, SPEC §11).

A flight algorithm distinguishes these cases, and so does every sunsim dataset: each frame that
returns no angle carries exactly one code, stored as a CF flag variable (``flag_values`` and
``flag_meanings`` from :data:`CF_FLAG_ATTRS`). The codes are checked in the order of
:class:`Reason` (the first that applies is the one recorded): a dark frame is also too dim, but
it is recorded as dark.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from sunsim import cf


class Reason(IntEnum):
    """The reason code of one frame (0: the frame returned an angle)."""

    #: the frame returned an angle
    VALID = 0
    #: no light: the peak is within the detection gate (5 robust σ) of the background
    DARK = 1
    #: light, but the peak above the offset is below the illumination threshold
    TOO_DIM = 2
    #: a pixel of the spot or band sits at the ADC ceiling (or the full well)
    SATURATED = 3
    #: the lit region is wider than a sun band can be (a sunlit Earth, stray light)
    NOT_BAND_LIKE = 4
    #: more than one band-like peak
    TWO_BANDS = 5
    #: the band (above half its peak) touches the first or last pixel of the array
    CLIPPED = 6
    #: the frame passed the checks above, and the algorithm or solver refused it
    ALGORITHM_REFUSED = 7


#: What each code means, in the words tables and docs use.
MEANINGS: dict[Reason, str] = {
    Reason.VALID: "returned an angle",
    Reason.DARK: "dark (no light above the noise)",
    Reason.TOO_DIM: "too dim (peak below the illumination threshold)",
    Reason.SATURATED: "saturated (pixels at the ADC ceiling)",
    Reason.NOT_BAND_LIKE: "not band-like (lit region too wide: Earth or stray light)",
    Reason.TWO_BANDS: "two bands",
    Reason.CLIPPED: "band clipped at the array's end",
    Reason.ALGORITHM_REFUSED: "the algorithm's own refusal",
}
#: Short names: the CF ``flag_meanings`` words.
NAMES: dict[Reason, str] = {r: r.name.lower() for r in Reason}
#: CF attributes of a reason-code variable (int8).
CF_FLAG_ATTRS = cf.flag_attrs(
    [int(r) for r in Reason], [NAMES[r] for r in Reason], "why the frame returned no angle",
    definition="; ".join(f"{int(r)} {NAMES[r]}: {MEANINGS[r]}" for r in Reason)
               + " (docs/accuracy.md §6)")


def first_reason(*checks: tuple[Reason, np.ndarray]) -> np.ndarray:
    """Per frame, the first reason whose mask is True (int8, :attr:`Reason.VALID` where none).

    ``checks``: (reason, boolean mask) pairs in the order they are applied; masks broadcast.
    """
    shape = np.broadcast_shapes(*(np.shape(m) for _, m in checks)) if checks else ()
    out = np.zeros(shape, dtype=np.int8)
    for reason, mask in reversed(checks):
        out = np.where(np.broadcast_to(mask, shape), np.int8(reason), out)
    return out


def combine(*codes: np.ndarray) -> np.ndarray:
    """One code per frame from several detectors' codes: the first non-valid one."""
    out = np.zeros(np.broadcast_shapes(*(np.shape(c) for c in codes)), dtype=np.int8)
    for c in reversed(codes):
        out = np.where(np.asarray(c) != Reason.VALID, np.asarray(c, dtype=np.int8), out)
    return out


def with_refusals(checked: np.ndarray, error: np.ndarray) -> np.ndarray:
    """Per frame: :attr:`Reason.VALID` where it returned an angle (``error`` finite); else the
    checks' code ``checked``, or :attr:`Reason.ALGORITHM_REFUSED` where it passed them.
    ``checked`` broadcasts over ``error``'s shape. (A kind whose algorithms do not refuse a
    frame the checks failed, a saturated APS spot say, still records the angle as valid.)"""
    checked = np.broadcast_to(np.asarray(checked, np.int8), np.shape(error))
    ok = np.isfinite(error)
    refused = np.where(checked == Reason.VALID, np.int8(Reason.ALGORITHM_REFUSED), checked)
    return np.where(ok, np.int8(Reason.VALID), refused).astype(np.int8)


def counts(codes: np.ndarray) -> dict[Reason, int]:
    """How many frames carry each invalid reason (only those that occur), most common first."""
    values, n = np.unique(np.asarray(codes).ravel(), return_counts=True)
    found = {Reason(int(v)): int(k) for v, k in zip(values, n, strict=True)
             if int(v) != Reason.VALID}
    return dict(sorted(found.items(), key=lambda kv: (-kv[1], kv[0])))


def most_common(codes: np.ndarray) -> tuple[Reason, float] | None:
    """The most common invalid reason and its share of all frames; None if every frame is
    valid."""
    found = counts(codes)
    if not found:
        return None
    reason, n = next(iter(found.items()))
    return reason, n / max(np.size(codes), 1)


def label(reason: Reason) -> str:
    """The code's name as tables write it: 'too dim', 'not band like'."""
    return NAMES[reason].replace("_", " ")


def most_common_text(codes: np.ndarray) -> str:
    """'clipped 33%': the most common invalid reason and its share; '–' if every frame is
    valid."""
    found = most_common(codes)
    return "–" if found is None else f"{label(found[0])} {found[1]:.0%}"


def describe(codes: np.ndarray) -> str:
    """'all valid' or 'clipped 33 %, too dim 2 %': the invalid reasons with their shares."""
    found = counts(codes)
    total = max(np.size(codes), 1)
    if not found:
        return "all valid"
    return ", ".join(f"{label(r)} {n / total:.0%}" for r, n in found.items())
