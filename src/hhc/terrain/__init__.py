"""Ground profiles along the travel distance and their time series at the machine (Section V)."""

from hhc.terrain.iso8608 import ISO8608_GD_N0_M3, iso8608_profile, iso8608_psd_m3
from hhc.terrain.measured import read_terrain_csv
from hhc.terrain.profiles import (
    Flat,
    Ramp,
    SampledTerrain,
    Sine,
    Step,
    SweptSine,
    Terrain,
    TrapezoidBlocks,
)
from hhc.terrain.travel import DEFAULT_HEADER_LEAD_M, GroundSeries, Travel

__all__ = [
    "Terrain",
    "Flat",
    "Step",
    "Ramp",
    "Sine",
    "SweptSine",
    "TrapezoidBlocks",
    "SampledTerrain",
    "iso8608_profile",
    "iso8608_psd_m3",
    "ISO8608_GD_N0_M3",
    "read_terrain_csv",
    "Travel",
    "GroundSeries",
    "DEFAULT_HEADER_LEAD_M",
]
