"""Shared fixtures for the command-line tests (``run_cli`` is in tests/conftest.py)."""
