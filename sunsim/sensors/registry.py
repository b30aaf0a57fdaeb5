"""The registry of sensor kinds: one entry per kind, filled by the kinds themselves.

A kind is one folder under :mod:`sunsim.sensors`; its module subclasses :class:`SensorKind` with
``kind="<name>"`` (the scene's ``kind`` field), which registers it. :data:`KIND_MODULES` names
the module of each kind so that the registry imports a kind only when it is asked for: adding a
kind is its folder plus one line here.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, ClassVar

from sunsim.errors import SunsimInputError
from sunsim.sensors.scoring import default_fov_deg
from sunsim.sensors.settings import DerivedSettings, neutral_settings

if TYPE_CHECKING:
    from sunsim.description.model import SensorDescription

KIND_MODULES = {
    "dss": "sunsim.sensors.dss.accuracy",
    "qpd": "sunsim.sensors.qpd.accuracy",
    "aps": "sunsim.sensors.aps.accuracy",
}


class SensorKind:
    """A sensor kind: its accuracy workflow (and, per kind, its layout and algorithms).

    Subclasses set ``run_accuracy(desc, cfg, *, progress) -> xarray.Dataset`` and may override
    the hooks below, each documented here once:

    - ``geometric_field_deg(desc) -> float``: the widest square field (deg) the design's
      geometry reaches; a requested field beyond it is refused (docs/accuracy.md §5). Default:
      the opening's centre projects onto the detector.
    - ``derive_settings(desc, optics="auto") -> DerivedSettings``: the firmware settings the
      scene's ``[electronics]`` leaves None, derived from the nominal design (below).
    """

    registry: ClassVar[dict[str, type[SensorKind]]] = {}
    name: ClassVar[str]

    @staticmethod
    def geometric_field_deg(desc: SensorDescription) -> float:
        """Half-angle (deg) of the widest square field the geometry reaches."""
        return default_fov_deg(desc)

    def __init_subclass__(cls, *, kind: str, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        cls.name = kind
        SensorKind.registry[kind] = cls

    @staticmethod
    def derive_settings(desc: SensorDescription, optics: str = "auto") -> DerivedSettings:
        """The firmware settings of nominal design ``desc`` that its ``[electronics]`` leaves
        None (``max_exposure_code``, ``illumination_threshold``, ``sun_band_max_width_px``),
        derived by the kind; values the scene sets are kept and listed as explicit.

        ``optics``: the direct-light model of any render the derivation makes. This default
        derives nothing (no field, the scene's values unchanged): the electronics model's
        neutral fallbacks then apply (:mod:`sunsim.electronics.line_array`). A kind overrides
        it with a static method of the same signature (:mod:`sunsim.sensors.dss.settings`).
        """
        return neutral_settings(desc)


def sensor_kind(kind: str) -> type[SensorKind]:
    """The registered class of ``kind``, importing its module on first use."""
    if kind not in SensorKind.registry:
        if kind not in KIND_MODULES:
            raise SunsimInputError(f"unknown sensor kind; kinds: {', '.join(KIND_MODULES)}",
                                   field=kind)
        import_module(KIND_MODULES[kind])
    return SensorKind.registry[kind]
