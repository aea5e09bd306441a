"""A sweep without a sweep file: the block test's case is built once and varied (the delay
of the machine, the controller kept as designed for 0.3 s), and each variant is analysed
and run. `hhc sweep FILE.toml` does the same from a file, resumable and on both cores.

    python examples/delay_sweep.py [OUT_DIR]
"""

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import hhc

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="hhc-sweep-"))
out.mkdir(parents=True, exist_ok=True)
scenario, source = hhc.load_scenario("paper-blocks")
nominal = hhc.scenario_case(scenario, source, {"controller.design": "pi-eq30", "duration_s": 30.0})

rows = []
for delay_s in (0.1, 0.2, 0.3, 0.4, 0.5):
    case = nominal.perturbed(delay_s=delay_s)  # the machine's delay; same controller
    fig = case.loop_figures()  # exact-delay analysis, as hhc limits
    rms = hhc.run_case(case).summary()["rms_error_m"]
    rows.append((delay_s, fig.bandwidth_hz, rms))
    print(f"delay {delay_s:.1f} s: bandwidth {fig.bandwidth_hz:.3f} Hz, RMS {100 * rms:.2f} cm")

f, ax = plt.subplots(figsize=(5, 3.5))
ax.plot([r[0] for r in rows], [100 * r[2] for r in rows], "o-")
ax.set_xlabel("transport delay (s)")
ax.set_ylabel("RMS height error (cm)")
ax.set_title("PI of Eq. (30) on the block test")
f.tight_layout()
f.savefig(out / "delay_sweep.png")
print(f"figure in {out}")
