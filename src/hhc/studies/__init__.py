"""Studies built on the simulator: the ground speed a controller sustains, robustness."""
