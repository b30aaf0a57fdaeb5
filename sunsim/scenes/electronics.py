"""The ``[electronics]`` section of a scene file (placeholder until the frame model lands)."""

from __future__ import annotations

from sunsim.scenes.base import StrictModel


class Electronics(StrictModel):
    """Detector electronics parameters; reserved."""

    model_config = StrictModel.model_config | {"extra": "allow"}
