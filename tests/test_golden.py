"""Every shipped scenario, controller and study gives the numbers it gave before the refactor.

``tests/reference/golden_before_refactor.json`` holds the ``--json`` output of the commands
in ``tests/reference/golden_commands.py`` as the code at the commit named in the file gave
them (written by ``tests/reference/make_golden.py``), when the controller was sampled and
held at every 1 ms integration step. The default controller is now continuous, which moves
the simulated numbers by design (paper-blocks RMS in the third digit); so the time runs are
checked against that file with the old timing (``controller.period_s = 0.001``), and
``golden_regression.json`` (the same commands on the restructured code) holds today's
default numbers. Here the commands run on the current code and every number must agree
within 1e-12 relative (1e-15 absolute for numbers
that are zero up to rounding); integers, booleans and strings exactly. Keys the current
output adds are allowed; keys it lost are not. Numbers that changed by design are listed in
``CHANGED_BY_DESIGN`` with the reason.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re
import sys
from pathlib import Path

import pytest

from hhc.cli import main

REFERENCE = Path(__file__).parent / "reference"
sys.path.insert(0, str(REFERENCE))
from golden_commands import COMMANDS  # noqa: E402

GOLDEN = json.loads((REFERENCE / "golden_regression.json").read_text())["commands"]
BEFORE = json.loads((REFERENCE / "golden_before_refactor.json").read_text())["commands"]

REL = 1e-12
ABS = 1e-15
#: Numbers that changed on purpose: (command key, regular expression on the JSON path) ->
#: (relative tolerance against the old value, why). The controllers' loop figures were read
#: off an 8000-point grid (bandwidth: the first grid point past the level, no root finding)
#: and now come from the exact-delay analysis of ``hhc limits`` (root-found crossings,
#: refined grid, the actuator path of the case): they move by at most a few per cent.
_LOOP = r"\.(bandwidth_hz|bandwidth_3db_hz|ms|delay_margin_s)$"
_WHY = "loop figures from the exact-delay analysis instead of a grid"
_VALVE = "the valve stepped exactly instead of by RK4 at 1 ms"
CHANGED_BY_DESIGN: dict[tuple[str, str], tuple[float, str]] = {
    ("limits controllers", r"\.designs\[\d+\]" + _LOOP): (0.05, _WHY),
    ("compare blocks robust", r"^compare blocks robust\[\d+\]" + _LOOP): (0.05, _WHY),
    ("compare blocks speed", r"^compare blocks speed\[\d+\]" + _LOOP): (0.05, _WHY),
    ("sweep delay-v1", r"\.rows\[\d+\]" + _LOOP): (0.05, _WHY),
    # The valve of Eq. (22) is stepped exactly over the command between history nodes,
    # where RK4 stepped it at 1 ms (its error there ~1e-9 of the valve's response): the
    # sine sweep's gain moved by 7e-14 dB (3e-10 of this difference of two nearly equal
    # gains), the robustness study's errors (perturbed valves) by at most 1.0e-9.
    **{(f"simulate paper-bode-{v}", r"\.max_gain_error_db$"): (1e-9, _VALVE) for v in ("v1", "v2")},
    ("compare blocks robust", r"\.(worst_rms_error_m|robustness\.\w+\.(median|worst))$"): (
        1e-8,
        _VALVE,
    ),
}


def _changed(command: str, path: str) -> float | None:
    for (cmd, pattern), (tol, _) in CHANGED_BY_DESIGN.items():
        if cmd == command and re.search(pattern, path):
            return tol
    return None


def run_json(argv: list[str], out: Path) -> object:
    args = [str(out) if a == "OUT" else a for a in argv]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.suppress(SystemExit):
        main(args)
    return json.loads(buf.getvalue())


def compare(command: str, old: object, new: object, path: str, errors: list[str]) -> None:
    rel = _changed(command, path)
    if isinstance(old, dict):
        if not isinstance(new, dict):
            errors.append(f"{path}: was an object, now {type(new).__name__}")
            return
        for k, v in old.items():
            if k not in new:
                errors.append(f"{path}.{k}: missing")
            else:
                compare(command, v, new[k], f"{path}.{k}", errors)
    elif isinstance(old, list):
        if not isinstance(new, list) or len(new) != len(old):
            errors.append(f"{path}: list of {len(old)}, now {new!r:.80}")
            return
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            compare(command, a, b, f"{path}[{i}]", errors)
    elif isinstance(old, float) and not isinstance(new, bool) and isinstance(new, (int, float)):
        if not math.isclose(old, new, rel_tol=REL if rel is None else rel, abs_tol=ABS):
            errors.append(f"{path}: {old!r} -> {new!r}")
    elif isinstance(old, str) and old.startswith("/tmp/") and isinstance(new, str):
        # a file in the temporary output directory: the same file name
        if Path(old).name != Path(new).name:
            errors.append(f"{path}: {old!r} -> {new!r}")
    elif old != new or type(old) is not type(new):
        errors.append(f"{path}: {old!r} -> {new!r}")


@pytest.mark.parametrize(
    "key, argv",
    [
        pytest.param(key, argv, id=key, marks=[pytest.mark.slow] if slow else [])
        for key, argv, slow in COMMANDS
    ],
)
def test_same_numbers_as_before_the_refactor(key, argv, tmp_path):
    assert GOLDEN[key]["argv"] == argv, "the command list and the golden file disagree"
    errors: list[str] = []
    compare(key, GOLDEN[key]["output"], run_json(argv, tmp_path), key, errors)
    assert not errors, f"{len(errors)} differences, first: " + "; ".join(errors[:8])


def test_the_comparison_can_fail():
    errors: list[str] = []
    compare("x", {"a": [1.0, 2, "s"], "b": True}, {"a": [1.0 + 1e-9, 2, "s"], "b": 1}, "x", errors)
    assert errors == ["x.a[0]: 1.0 -> 1.000000001", "x.b: True -> 1"]


#: The time runs whose controller has no period of its own (continuous by default today):
#: with the period set to the 1 ms step they run the pre-refactor timing.
_OLD_TIMING = ["--set", "controller.period_s=0.001"]
#: paper-bode's numbers are sine fits over 150 s of 1 ms steps, in which the restructured
#: kernel's reordered sums move the fitted gain and phase by ~1e-12 relative (measured
#: 1.4e-12); the max errors are differences of such numbers. Their tolerance is stated here.
_BODE_REL = 1e-11
_BODE_ABS = 1e-9


@pytest.mark.parametrize(
    "key",
    [
        pytest.param(key, id=key, marks=[pytest.mark.slow])
        for key, argv, _slow in COMMANDS
        if argv[0] == "simulate" or argv[0] == "limits"
    ],
)
def test_the_old_timing_gives_the_numbers_from_before_the_refactor(key, tmp_path):
    entry = BEFORE[key]
    argv = list(entry["argv"])
    scenario_has_period = "field-iso-c" in key  # its controller runs at 10 ms of its own
    if argv[0] == "simulate" and not scenario_has_period:
        argv += _OLD_TIMING
    errors: list[str] = []
    compare(key, entry["output"], run_json(argv, tmp_path), key, errors)
    if "paper-bode" in key:
        errors = [e for e in errors if not _close_bode(e)]
    assert not errors, f"{len(errors)} differences, first: " + "; ".join(errors[:8])


def _close_bode(error: str) -> bool:
    """A paper-bode difference within the stated sine-fit tolerance."""
    m = re.match(r".*: (\S+) -> (\S+)$", error)
    if m is None:
        return False
    old, new = float(m.group(1)), float(m.group(2))
    return math.isclose(old, new, rel_tol=_BODE_REL, abs_tol=_BODE_ABS)
