"""hhc: combine harvester header height control."""

__version__ = "0.1.0"
