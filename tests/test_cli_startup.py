"""Start-up: what ``hhc --help`` and ``hhc limits`` import (the start-up targets: --help < 0.5 s,
``hhc limits --json`` < 3 s). Measured times live in the benchmark; this guards the cause."""

import subprocess
import sys

import pytest

PROBE = """
import sys
from hhc.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
heavy = ("numpy", "control", "scipy", "matplotlib", "numba", "pandas", "pydantic", "dask", "osqp")
print("\\n" + " ".join(m for m in heavy if m in sys.modules), file=sys.stderr)
"""


def _imported(*args: str) -> set[str]:
    proc = subprocess.run(
        [sys.executable, "-c", PROBE, *args], capture_output=True, text=True, check=True
    )
    return set(proc.stderr.strip().splitlines()[-1].split()) if proc.stderr.strip() else set()


def test_help_imports_nothing_heavy():
    # python-control with scipy.signal and matplotlib was 1.2 s of imports, pydantic and the
    # machine's models 0.1 s, numpy (imported by cli.limits, cli.model and cli.simulate at
    # module level) 0.1 s: --help needs none of them
    assert _imported("--help") == set()


@pytest.mark.parametrize("command", ["simulate", "compare", "sweep", "report", "limits"])
def test_command_help_imports_no_numerics(command):
    # a command's --help reads its options only; typer itself imports pydantic to parse a
    # command's parameters (typer._adapters), so pydantic is allowed here
    assert _imported(command, "--help") <= {"pydantic"}


def test_limits_imports_no_simulator(tmp_path):
    # the limits analysis needs python-control, scipy, matplotlib and the machine's
    # parameters (pydantic), not the simulator's numba, the sweeps' pandas/dask or osqp
    got = _imported("limits", "--json", "--out", str(tmp_path))
    assert got == {"numpy", "control", "scipy", "matplotlib", "pydantic"}
    assert (tmp_path / "fig10_root_locus.svg").stat().st_size > 5000
