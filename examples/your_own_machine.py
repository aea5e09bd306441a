"""Your own machine: a machine file with a lighter header and a faster valve. The plant
factory follows the machine (Eq. 20 is the paper combine's; other mechanics get the
nonlinear model linearized at the operating point), and a scenario runs on it.

    python examples/your_own_machine.py [OUT_DIR]
"""

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import hhc

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="hhc-machine-"))
out.mkdir(parents=True, exist_ok=True)
machine_file = out / "my-combine.toml"
machine_file.write_text(
    'name = "light header, fast valve"\n'
    "m_h_kg = 4200.0          # kg\n"
    "I_h_kg_m2 = 19000.0      # kg m^2 about the pivot A\n"
    "delay_s = 0.15           # s\n"
    "valve_bandwidth_hz = 15.0\n",
    encoding="utf-8",
)
machine = hhc.load_machine(machine_file)

plant = hhc.make_plant("auto", machine)  # follows the machine
print(f"plant: {plant.label}")
study = hhc.limits_study(machine, "auto")
pi = study.case("PI-eq30")
print(f"{pi.name}: bandwidth {pi.bandwidth_hz:.3f} Hz, delay margin {pi.delay_margin_s:.2f} s")

# the same machine in the block test: its keys as machine.<key> overrides of the scenario
overrides = {f"machine.{k}": v for k, v in machine.model_dump().items() if k != "identified"}
scenario, source = hhc.load_scenario("paper-blocks")
case = hhc.scenario_case(scenario, source, overrides)
summary = hhc.run_case(case).summary()
print(
    f"block test on {machine.name}: delay {summary['delay_s']} s, "
    f"RMS error {100 * summary['rms_error_m']:.2f} cm"
)
