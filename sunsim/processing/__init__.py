"""The sensors' flight algorithms: band centroiding, calibration, angle solve, quadrant ratios."""
