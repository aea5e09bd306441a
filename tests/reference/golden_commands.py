"""The ``hhc`` commands whose JSON output is frozen in ``golden_before_refactor.json``.

Each entry is (key, argv, slow). ``make_golden.py`` runs them against the code before the
refactor; ``tests/test_golden.py`` runs them against the current code and compares.
``OUT`` in an argv is replaced by a temporary directory.
"""

from __future__ import annotations

ALL_DESIGNS = "pi-eq30,pi-tuned,smith,lqg,skyhook,lookahead-sensor,lookahead-map"

SCENARIOS = [
    f"{name}{version}"
    for name in ("paper-step", "paper-bode", "paper-blocks", "field-iso-c")
    for version in ("-v1", "-v2")
]

COMMANDS: list[tuple[str, list[str], bool]] = [
    *[
        (f"simulate {name}", ["simulate", name, "--json", "--out", "OUT"], "field" in name)
        for name in SCENARIOS
    ],
    ("limits", ["limits", "--json", "--out", "OUT"], False),
    ("limits valve", ["limits", "--json", "--actuator", "valve", "--out", "OUT"], False),
    ("limits linearized", ["limits", "--json", "--plant", "linearized", "--out", "OUT"], False),
    ("limits nonlinear", ["limits", "--json", "--plant", "nonlinear", "--out", "OUT"], True),
    (
        "limits controllers",
        ["limits", "--json", "--controllers", ALL_DESIGNS, "--out", "OUT"],
        True,
    ),
    (
        "compare blocks robust",
        [
            "compare",
            "paper-blocks",
            "--controllers",
            ALL_DESIGNS,
            "--robust-runs",
            "2",
            "--no-speed",
            "--set",
            "sensor.noise_std_m=0.005",
            "--set",
            "sensor.period_s=0.01",
            "--json",
            "--out",
            "OUT",
        ],
        True,
    ),
    (
        "compare blocks speed",
        [
            "compare",
            "paper-blocks",
            "--controllers",
            "pi-eq30,lookahead-map",
            "--robust-runs",
            "0",
            "--json",
            "--out",
            "OUT",
        ],
        True,
    ),
    ("sweep delay-v1", ["sweep", "delay-v1", "--workers", "1", "--json", "--out", "OUT"], True),
]
