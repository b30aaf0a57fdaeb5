"""The 2-D position-sensitive-detector (PSD) fine sun sensor (docs/psd.md)."""
