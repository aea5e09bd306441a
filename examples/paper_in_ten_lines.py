"""The paper in ten lines: Eq. (20), the PI of Eq. (30) with the exact 0.3 s delay, and the
block test of Figs. 13-15 (case 3). Writes two figures to OUT_DIR (default: a temp dir).

    python examples/paper_in_ten_lines.py [OUT_DIR]
"""

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no window: figures go to files

import hhc

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="hhc-paper-"))
out.mkdir(parents=True, exist_ok=True)

P = hhc.published_plant()  # Eq. (20), a control.TransferFunction
loop = hhc.analyze_loop(P, hhc.PI_EQ30, hhc.velocity_command_path(hhc.MachineParams()), "Eq. 30")
print(
    f"PI of Eq. (30), 0.3 s delay: bandwidth {loop.bandwidth_hz:.3f} Hz (paper 0.17 Hz), "
    f"Ms {loop.ms:.2f}, delay margin {loop.delay_margin_s:.2f} s"
)
loop.sensitivity.plot().savefig(out / "sensitivity.png")

scenario, source = hhc.load_scenario("paper-blocks")
case = hhc.scenario_case(scenario, source, case="case3-combine-delay")  # built once
run = hhc.run_case(case)
print(f"block test, case 3: RMS error {100 * run.summary()['rms_error_m']:.2f} cm")
run.result.plot(label="case 3").savefig(out / "blocks_case3.png")
print(f"figures in {out}")
