"""The sensor-kind interface (sunsim/sensors/registry.py): every kind answers every hook, and
nothing outside the kinds' folders branches on a kind's name."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from sunsim.description import presets
from sunsim.errors import SunsimInputError
from sunsim.sensors.registry import KIND_MODULES, SensorKind, checked_algorithms, sensor_kind

ROOT = Path(__file__).resolve().parents[2] / "sunsim"
#: A comparison of a kind with a kind's name: what a new kind would have to learn.
KINDS = "|".join(KIND_MODULES)
KIND_BRANCH = re.compile(rf"""\bkind\s*(==|!=)\s*["']({KINDS})["']""")


def first_preset(kind: str):
    """The first built-in preset of ``kind``: every kind ships one."""
    return next(d for d in map(presets.load, presets.names()) if d.kind == kind)


def test_no_kind_branches_outside_the_kinds():
    hits = [f"{p.relative_to(ROOT)}:{n}" for folder in ("experiments", "cli", "plots")
            for p in sorted((ROOT / folder).rglob("*.py"))
            for n, line in enumerate(p.read_text().splitlines(), 1) if KIND_BRANCH.search(line)]
    assert hits == []


@pytest.mark.parametrize("kind", list(KIND_MODULES))
def test_every_kind_answers_every_hook(kind):
    cls = sensor_kind(kind)
    for hook in ("run_accuracy", "plan", "check_algorithms", "readout"):
        assert getattr(cls, hook) is not getattr(SensorKind, hook), hook
    assert cls.judged[0] in cls.builtins
    desc = first_preset(kind)
    assert 0.0 < cls.default_field_deg(desc) <= cls.geometric_field_deg(desc) + 1e-9
    readout = cls.readout(desc)
    assert all(readout.full_scale_dn(i) > 0 for i in range(len(desc.detector)))


@pytest.mark.parametrize("kind", list(KIND_MODULES))
def test_unknown_algorithms_are_refused_naming_the_flag(kind):
    with pytest.raises(SunsimInputError) as exc:
        checked_algorithms(kind, ("no-such-algorithm",))
    assert exc.value.field == "--algorithm"
    checked_algorithms(kind, (sensor_kind(kind).builtins[0],))  # a built-in passes
