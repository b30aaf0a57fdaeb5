"""Sun, Earth, filter, detector electronics and analytic reference models."""
