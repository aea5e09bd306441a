"""Shared test setup: figures are drawn with matplotlib's non-interactive Agg backend, here and
in every subprocess the tests start (the doctests and examples/ plot too)."""

import os

os.environ["MPLBACKEND"] = "Agg"

import matplotlib

matplotlib.use("Agg")
