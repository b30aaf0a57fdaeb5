"""Bridges from sunsim's sensor models to other simulators (optional extras, docs/basilisk.md).

Each bridge imports :mod:`sunsim.model` (numpy only), never the renderer.
"""
