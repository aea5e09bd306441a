"""A measured field profile from a CSV file: the nonlinear combine drives over it with the
tires on the ground; the run converts to a pandas frame and to python-control's
TimeResponseData (so control.time_response_plot works).

    python examples/field_csv.py [OUT_DIR]

The CSV here is made up (two bumps and a dip); a real one has the same two columns, with the
units in the header (distance_m, elevation_mm).
"""

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import control
import numpy as np

import hhc

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="hhc-field-"))
out.mkdir(parents=True, exist_ok=True)
x = np.arange(0.0, 120.0, 0.1)
z_mm = (
    60 * np.exp(-(((x - 30) / 3) ** 2))
    + 40 * np.exp(-(((x - 70) / 5) ** 2))
    - 30 * ((x > 90) & (x < 95))
)
csv = out / "field.csv"
np.savetxt(
    csv,
    np.column_stack([x, z_mm]),
    delimiter=",",
    header="distance_m,elevation_mm",
    comments="",
    fmt="%.3f",
)

scenario, source = hhc.load_scenario(
    "field-iso-c",
    {"terrain": {"kind": "csv", "path": str(csv)}, "duration_s": 40.0},
)
run = hhc.run_case(hhc.scenario_case(scenario, source))
s = run.summary()
print(
    f"field CSV: RMS error {100 * s['rms_error_m']:.2f} cm, max {100 * s['max_error_m']:.2f} cm, "
    f"strikes {s['strikes']}"
)

frame = run.result.to_dataframe()  # indexed by time (s)
print(frame[["h_m", "error_m"]].describe().loc[["mean", "max"]])
data = run.result.to_time_response()
control.time_response_plot(data)
matplotlib.pyplot.gcf().savefig(out / "field_time_response.png")
run.result.plot(label="field CSV").savefig(out / "field_run.png")
print(f"figures in {out}")
