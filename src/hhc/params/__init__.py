"""Frozen, validated parameter sets (Tables I-II of the paper) and their TOML loading."""

from hhc.params.io import load_machine, machine_from_mapping, replace
from hhc.params.machine import PAPER_COMBINE, MachineParams

__all__ = ["MachineParams", "PAPER_COMBINE", "load_machine", "machine_from_mapping", "replace"]
