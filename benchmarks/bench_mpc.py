"""Real-time check of the preview MPC (``mpc-preview``); prints JSON.

The MPC's QP (:class:`hhc.controllers.mpc.PreviewMpc`: 20 move-blocked commands over the
delay plus 1 s of preview, velocity and stroke bounds) is solved with OSQP, warm-started,
at every 10 ms controller sample of two runs:

a. paper-blocks case 3 (nonlinear combine, 0.3 s delay) with the cylinder velocity limited
   to 0.03 m/s, so the bounds bind on every ramp;
b. field-iso-c (180 s, ISO 8608 class C at 2.5 m/s) with the lidar forward sensor over a
   crop with 20 % ground returns.

Reported per run: the solve time's median, 99th percentile and maximum as thread CPU time
(the solver's own work) and as wall-clock time (on a machine shared with other jobs it
includes the time the thread was preempted), and the ratio of the median to the median of
the unconstrained LQ-preview solve of the same cost (one matrix-vector product) in the same
process. Real-time budget: median < 1 ms, maximum < 5 ms.

Usage: ``python benchmarks/bench_mpc.py``
"""

from __future__ import annotations

import json

from hhc.scenarios import load_scenario
from hhc.scenarios.runner import run_scenario

RUNS = {
    "blocks_velocity_limited": (
        "paper-blocks",
        "case3-combine-delay",
        {"actuator.velocity_limit_m_s": 0.03},
    ),
    "field_lidar_crop": (
        "field-iso-c",
        None,
        {"controller.preview.forward_sensor": "lidar", "crop.ground_return_share": 0.2},
    ),
}


def _stats(name: str, case: str | None, extra: dict, constrained: bool) -> dict:
    spec, src = load_scenario(name)
    o = {"controller.design": "mpc-preview", "controller.mpc.constrained": constrained, **extra}
    s = run_scenario(spec, src, overrides=o, only=case).cases[0].summary()
    return {k: v for k, v in s.items() if k.startswith("mpc_")} | {"rms_error_m": s["rms_error_m"]}


def main() -> None:
    out = {}
    for key, (name, case, extra) in RUNS.items():
        qp = _stats(name, case, extra, True)
        lq = _stats(name, case, extra, False)
        out[key] = {
            "qp": qp,
            "lq_preview": lq,
            "median_ratio_qp_over_lq": qp["mpc_solve_median_s"] / lq["mpc_solve_median_s"],
            "meets_budget_cpu": qp["mpc_solve_median_s"] < 1e-3 and qp["mpc_solve_max_s"] < 5e-3,
            "meets_budget_wall": qp["mpc_wall_median_s"] < 1e-3 and qp["mpc_wall_max_s"] < 5e-3,
        }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
