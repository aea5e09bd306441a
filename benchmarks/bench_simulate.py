"""Benchmark hhc's closed-loop engine against python-control baselines; prints JSON.

All cases: 60 s at a 1 ms step, delay T = 0.3 s (Section III-A), PI of Eq. (30).

a. Eq. (20) plant, PI, exact delay. Baseline: python-control with a Pade(5) delay and
   ``control.forced_response`` on the closed loop.
b. Linearized plant (Eqs. 17-19; the nonlinear model has not landed) with delay, the
   Eq. (22) valve, current and velocity saturation, valve dead band and a position dead
   zone. Baseline: ``control.input_output_response`` on a nonlinear I/O system with the
   same actuator and a Pade(5) delay.
c. A batch of 1000 runs of (b) over seeded ISO 8608 class C terrain (header-only travel
   at 2 m/s): runs per second.

Deviations are the largest |h - h_ref_solution| against the exact-delay method-of-steps
reference :func:`hhc.sim.reference.reference_response` (scipy ``solve_ivp``). hhc times
are medians over repeats after a warm-up run (numba compilation excluded) and include
building the loop (discretization) and sampling the inputs.

Usage: ``python benchmarks/bench_simulate.py [--quick]`` (``--quick``: 100 batch runs and no
(b) baseline, for a smoke test).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import control
import numpy as np

from hhc import paper
from hhc.models.published import published_plant
from hhc.sim import ActuatorConfig, ControllerConfig, StepConfig, linearized, numba_threads, prepare, published
from hhc.sim.reference import ReferenceLoop, reference_response
from hhc.terrain import Travel, iso8608_profile

DURATION_S = 60.0
DT_S = 1e-3
KP, KI = paper.EQ30_KP, paper.EQ30_KI
DELAY_S = paper.DELAY_S
STEP_AT_S = 1.0


def _median_time(fn, repeats: int) -> tuple[float, object]:
    out = fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def _step(height_m: float):
    return lambda t: np.where(np.asarray(t) >= STEP_AT_S, height_m, 0.0)


# --- case a ---------------------------------------------------------------------------------
def case_a(repeats: int) -> dict:
    ref = _step(0.1)
    step = StepConfig(duration_s=DURATION_S, dt_s=DT_S)
    ctrl = ControllerConfig.pi(KP, KI)
    act = ActuatorConfig(delay_s=DELAY_S)

    # both sides start from a built plant model and time building the loop and simulating
    plant = published()
    plant_tf = published_plant()

    def hhc_run():
        return prepare(plant, ctrl, act, step=step).run(reference_m=ref)

    hhc_s, res = _median_time(hhc_run, repeats)
    t = np.arange(int(round(DURATION_S / DT_S)) + 1) * DT_S

    def baseline():
        num, den = control.pade(DELAY_S, 5)
        loop = control.tf([KP, KI], [1.0, 0.0]) * control.tf(num, den) * plant_tf
        return control.forced_response(control.feedback(loop, 1), t, ref(t)).outputs

    base_s, base_h = _median_time(baseline, max(1, repeats // 4))
    _, h_ref = reference_response(plant.a, plant.b, plant.c, ReferenceLoop(kp=KP, ki=KI, delay_s=DELAY_S), DURATION_S,
                                  lambda s: float(ref(s)))
    return {
        "hhc_s": hhc_s,
        "baseline_s": base_s,
        "ratio": base_s / hhc_s,
        "max_dev_m": float(np.max(np.abs(res.h_m - h_ref))),
        "baseline_max_dev_m": float(np.max(np.abs(np.asarray(base_h).ravel() - h_ref))),
        "diverged": res.diverged,
    }


# --- case b ---------------------------------------------------------------------------------
B_ACT = ActuatorConfig(delay_s=DELAY_S, valve=True, current_limit_a=1.5, velocity_limit_m_s=0.04, dead_band_a=0.02)
B_DEAD_ZONE_M = 0.01
B_STEP_M = 0.2


def _b_loop(plant=None):
    return prepare(
        plant or linearized(), ControllerConfig.pi(KP, KI, dead_zone_m=B_DEAD_ZONE_M), B_ACT,
        step=StepConfig(duration_s=DURATION_S, dt_s=DT_S),
    )


def _b_reference(ground=None, reference=None):
    plant = linearized()
    loop = ReferenceLoop(
        kp=KP, ki=KI, dead_zone_m=B_DEAD_ZONE_M, delay_s=DELAY_S, current_limit_a=B_ACT.current_limit_a,
        velocity_limit_m_s=B_ACT.velocity_limit_m_s, dead_band_a=B_ACT.dead_band_a,
        valve_omega_rad_s=B_ACT.valve_omega_rad_s, valve_damping=B_ACT.valve_damping,
    )
    reference = reference or (lambda s: float(_step(B_STEP_M)(s)))
    return reference_response(plant.a, plant.b, plant.c, loop, DURATION_S, reference, ground)[1]


def _b_iosys():
    """The (b) loop as one python-control nonlinear I/O system (continuous controller)."""
    plant = linearized()
    ap, bp, cp = plant.a, plant.b[:, 0], plant.c[0]
    dsys = control.ss(control.tf(*control.pade(DELAY_S, 5)))
    ad, bd, cd, dd = dsys.A, dsys.B[:, 0], dsys.C[0], float(dsys.D[0, 0])
    nd, npl = ad.shape[0], ap.shape[0]
    w, zeta = B_ACT.valve_omega_rad_s, B_ACT.valve_damping
    kh, ilim, db, vlim = B_ACT.k_hydr_m_s_A, B_ACT.current_limit_a, B_ACT.dead_band_a, B_ACT.velocity_limit_m_s

    def updfcn(t, x, u, params):
        xi, xd, q, qd, xp = x[0], x[1 : 1 + nd], x[1 + nd], x[2 + nd], x[3 + nd :]
        e = u[0] - cp @ xp
        in_zone = abs(e) <= B_DEAD_ZONE_M
        uc = (0.0 if in_zone else KP * e) + xi
        cur = max(-ilim, min(ilim, uc / kh))
        flow = 0.0 if abs(cur) <= db else cur - math.copysign(db, cur)
        v = max(-vlim, min(vlim, kh * flow))
        saturated = abs(uc / kh) > ilim or abs(kh * cur) > vlim
        dxi = 0.0 if in_zone or (saturated and e * uc > 0) else KI * e
        v_delayed = cd @ xd + dd * v
        return np.concatenate(([dxi], ad @ xd + bd * v, [qd, w * w * (v_delayed - q) - 2 * zeta * w * qd], ap @ xp + bp * q))

    def outfcn(t, x, u, params):
        return np.array([cp @ x[3 + nd :]])

    return control.nlsys(updfcn, outfcn, states=1 + nd + 2 + npl, inputs=["r"], outputs=["h"], name="b_loop")


def case_b(repeats: int, run_baseline: bool) -> dict:
    ref = _step(B_STEP_M)
    plant = linearized()
    hhc_s, res = _median_time(lambda: _b_loop(plant).run(reference_m=ref), repeats)
    h_ref = _b_reference()
    out = {"hhc_s": hhc_s, "max_dev_m": float(np.max(np.abs(res.h_m - h_ref))), "diverged": res.diverged}
    if run_baseline:
        t = res.t_s
        sys_b = _b_iosys()
        t0 = time.perf_counter()
        resp = control.input_output_response(sys_b, t, ref(t), t_eval=t)
        base_s = time.perf_counter() - t0
        out.update(
            baseline_s=base_s,
            ratio=base_s / hhc_s,
            baseline_max_dev_m=float(np.max(np.abs(np.asarray(resp.outputs).ravel() - h_ref))),
        )
    return out


# --- case c ---------------------------------------------------------------------------------
def case_c(n_runs: int, check_reference: bool) -> dict:
    speed = 2.0
    travel = Travel(speed, header_only=True)
    length = speed * DURATION_S + 10.0
    t0 = time.perf_counter()
    terrains = [iso8608_profile("C", length, seed=i) for i in range(n_runs)]
    terrain_s = time.perf_counter() - t0
    loop = _b_loop()
    loop.run_batch(terrains[:2], travel, reference_m=0.2)  # warm-up / compile
    t0 = time.perf_counter()
    batch = loop.run_batch(terrains, travel, reference_m=0.2)
    batch_s = time.perf_counter() - t0
    out = {
        "runs_per_s": n_runs / batch_s,
        "n_runs": n_runs,
        "batch_s": batch_s,
        "terrain_generation_s": terrain_s,
        "numba_threads": numba_threads(),
        "diverged_runs": int(batch.diverged.sum()),
        "median_rms_error_m": float(np.median(batch.metrics[:, 0])),
    }
    if check_reference:
        single = loop.run(0.2, terrains[0], travel)
        g = terrains[0]
        h_ref = _b_reference(ground=lambda s: float(g.elevation_m(speed * s)), reference=lambda s: 0.2)
        out["max_dev_m"] = float(np.max(np.abs(single.h_m - h_ref)))
        out["run0_matches_batch"] = bool(np.allclose(batch.metrics[0], list(single.metrics.__dict__.values())))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="100 batch runs, no (b) baseline")
    parser.add_argument("--repeats", type=int, default=21)
    args = parser.parse_args(argv)
    result = {
        "a": case_a(args.repeats),
        "b": case_b(args.repeats, run_baseline=not args.quick),
        "c": case_c(100 if args.quick else 1000, check_reference=not args.quick),
        "settings": {"duration_s": DURATION_S, "dt_s": DT_S, "delay_s": DELAY_S, "kp": KP, "ki": KI},
    }
    json.dump(result, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
