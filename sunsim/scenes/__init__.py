"""Sensor descriptions (TOML, validated), trimesh geometry, Mitsuba scene construction, presets."""
