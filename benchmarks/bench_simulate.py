"""Benchmark hhc's closed-loop engine against python-control baselines; prints JSON.

All cases: 60 s at a 1 ms step, delay T = 0.3 s (Section III-A), PI of Eq. (30).

a. Eq. (20) plant, PI, exact delay. Baseline: python-control with a Pade(5) delay and
   ``control.forced_response`` on the closed loop.
b. The nonlinear plant (Eqs. 1-16, :class:`hhc.sim.NonlinearPlant`, from the equilibrium
   of the 0.2 m set point, a 0.2 m reference step at 1 s) with delay, the Eq. (22) valve,
   current and velocity saturation, valve dead band and a position dead zone. Baseline:
   ``control.input_output_response`` on one python-control ``NonlinearIOSystem`` of the
   same loop (the multibody model through its compiled kernel, the same nonlinearities,
   a Pade(5) delay).
c. A batch of 1000 runs of (b) over seeded ISO 8608 class C terrain (2 m/s, the tires on
   the terrain too, so it drives the body), reference = set point: runs per second.

Deviations are the largest |h - h_ref_solution| against exact-delay method-of-steps
references (scipy ``solve_ivp``, DOP853, rtol 1e-10): :func:`hhc.sim.reference.reference_response`
for (a), :func:`~hhc.sim.reference.reference_response_nonlinear` for (b) and run 0 of (c). hhc times
are medians over repeats after a warm-up run (numba compilation excluded) and include
building the loop (discretization) and sampling the inputs.

Usage: ``python benchmarks/bench_simulate.py [--quick]`` (``--quick``: 100 batch runs, no (b)
baseline and no nonlinear references, for a smoke test).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

import control
import numba
import numpy as np

from hhc import paper
from hhc.models import multibody as mb
from hhc.models.published import published_plant
from hhc.params.machine import MachineParams
from hhc.sim import (
    ActuatorConfig,
    ControllerConfig,
    NonlinearPlant,
    StepConfig,
    numba_threads,
    prepare,
    published,
)
from hhc.sim.reference import ReferenceLoop, reference_response, reference_response_nonlinear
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
def case_a(repeats: int, duration_s: float = DURATION_S) -> dict:
    ref = _step(0.1)
    step = StepConfig(duration_s=duration_s, dt_s=DT_S)
    ctrl = ControllerConfig.pi(KP, KI)
    act = ActuatorConfig(delay_s=DELAY_S)

    # both sides start from a built plant model and time building the loop and simulating
    plant = published()
    plant_tf = published_plant()

    def hhc_run():
        return prepare(plant, ctrl, act, step=step).run(reference_m=ref)

    hhc_s, res = _median_time(hhc_run, repeats)
    t = np.arange(int(round(duration_s / DT_S)) + 1) * DT_S

    def baseline():
        num, den = control.pade(DELAY_S, 5)
        loop = control.tf([KP, KI], [1.0, 0.0]) * control.tf(num, den) * plant_tf
        return control.forced_response(control.feedback(loop, 1), t, ref(t)).outputs

    base_s, base_h = _median_time(baseline, max(1, repeats // 4))
    _, h_ref = reference_response(
        plant.a,
        plant.b,
        plant.c,
        ReferenceLoop(kp=KP, ki=KI, delay_s=DELAY_S),
        duration_s,
        lambda s: float(ref(s)),
    )
    return {
        "hhc_s": hhc_s,
        "baseline_s": base_s,
        "ratio": base_s / hhc_s,
        "max_dev_m": float(np.max(np.abs(res.h_m - h_ref))),
        "baseline_max_dev_m": float(np.max(np.abs(np.asarray(base_h).ravel() - h_ref))),
        "diverged": res.diverged,
    }


# --- case b ---------------------------------------------------------------------------------
B_ACT = ActuatorConfig(
    delay_s=DELAY_S, valve=True, current_limit_a=1.5, velocity_limit_m_s=0.04, dead_band_a=0.02
)
B_DEAD_ZONE_M = 0.01
B_STEP_M = 0.2  # on top of the set point (machine default 0.2 m)
MACHINE = MachineParams()


def _b_ref_fn(set_point_m: float):
    return lambda t: set_point_m + np.where(np.asarray(t) >= STEP_AT_S, B_STEP_M, 0.0)


def _b_reference(
    set_point_m: float, duration_s: float = DURATION_S, reference=None, ground=None, tires=None
):
    """Exact-delay method-of-steps reference of the (b) loop (solve_ivp, rtol 1e-10)."""
    loop = ReferenceLoop(
        kp=KP,
        ki=KI,
        dead_zone_m=B_DEAD_ZONE_M,
        delay_s=DELAY_S,
        period_s=DT_S,
        k_hydr=B_ACT.k_hydr_m_s_A,
        current_limit_a=B_ACT.current_limit_a,
        velocity_limit_m_s=B_ACT.velocity_limit_m_s,
        dead_band_a=B_ACT.dead_band_a,
        valve_omega_rad_s=B_ACT.valve_omega_rad_s,
        valve_damping=B_ACT.valve_damping,
    )
    ref = _b_ref_fn(set_point_m)
    reference = reference or (lambda s: float(ref(s)))
    return reference_response_nonlinear(
        MACHINE, loop, duration_s, reference, ground_m=ground, tire_ground_m=tires
    )[1]


def _b_iosys(x0_plant: np.ndarray):
    """The (b) loop as one python-control ``NonlinearIOSystem``: continuous PI with dead zone,
    current limit, dead band and velocity limit, Pade(5) delay, Eq. (22) valve, and the
    multibody model (Eqs. 1-16) called through its compiled array kernel."""
    packed = mb.pack_params(MACHINE)
    dsys = control.ss(control.tf(*control.pade(DELAY_S, 5)))
    ad, bd, cd, dd = dsys.A, dsys.B[:, 0], dsys.C[0], float(dsys.D[0, 0])
    nd = ad.shape[0]
    w, zeta = B_ACT.valve_omega_rad_s, B_ACT.valve_damping
    kh, ilim, db, vlim = (
        B_ACT.k_hydr_m_s_A,
        B_ACT.current_limit_a,
        B_ACT.dead_band_a,
        B_ACT.velocity_limit_m_s,
    )
    u_plant = np.zeros(7)
    rhs, tip = mb.velocity_rhs_kernel, mb.tip_height_scalar
    ip = 3 + nd  # first plant state

    nan = np.full(x0_plant.size + ip, np.nan)

    def updfcn(t, x, u, params):
        try:
            return _updfcn(t, x, u)
        except ZeroDivisionError:
            # a rejected trial step of the adaptive solver left the linkage's geometry
            # (Eq. 1 has no solution there); NaN makes solve_ivp shrink the step
            return nan

    def _updfcn(t, x, u):
        xi, xd, q, qd, xp = x[0], x[1 : 1 + nd], x[1 + nd], x[2 + nd], x[ip:]
        e = u[0] - tip(xp[0], xp[1], xp[2], packed)
        in_zone = abs(e) <= B_DEAD_ZONE_M
        uc = (0.0 if in_zone else KP * e) + xi
        cur = max(-ilim, min(ilim, uc / kh))
        flow = 0.0 if abs(cur) <= db else cur - math.copysign(db, cur)
        v = max(-vlim, min(vlim, kh * flow))
        saturated = abs(uc / kh) > ilim or abs(kh * cur) > vlim
        dxi = 0.0 if in_zone or (saturated and e * uc > 0) else KI * e
        v_delayed = cd @ xd + dd * v
        u_plant[0] = q
        return np.concatenate(
            (
                [dxi],
                ad @ xd + bd * v,
                [qd, w * w * (v_delayed - q) - 2 * zeta * w * qd],
                rhs(xp, u_plant, packed),
            )
        )

    def outfcn(t, x, u, params):
        return np.array([tip(x[ip], x[ip + 1], x[ip + 2], packed)])

    x0 = np.concatenate([np.zeros(1 + nd + 2), x0_plant])
    return control.nlsys(
        updfcn, outfcn, states=x0.size, inputs=["r"], outputs=["h"], name="b_loop"
    ), x0


def case_b(
    repeats: int, run_baseline: bool, check_reference: bool = True, duration_s: float = DURATION_S
) -> dict:
    plant = NonlinearPlant(MACHINE)
    ref = _b_ref_fn(plant.set_point_m)
    step = StepConfig(duration_s=duration_s, dt_s=DT_S)
    ctrl = ControllerConfig.pi(KP, KI, dead_zone_m=B_DEAD_ZONE_M)
    hhc_s, res = _median_time(
        lambda: prepare(plant, ctrl, B_ACT, step=step).run(reference_m=ref), repeats
    )
    out = {"hhc_s": hhc_s, "diverged": res.diverged}
    h_ref = _b_reference(plant.set_point_m, duration_s) if check_reference else None
    if h_ref is not None:
        out["max_dev_m"] = float(np.max(np.abs(res.h_m - h_ref)))
    if run_baseline:
        t = res.t_s
        sys_b, x0 = _b_iosys(plant.equilibrium.state)
        t0 = time.perf_counter()
        resp = control.input_output_response(sys_b, t, ref(t), X0=x0, t_eval=t)
        base_s = time.perf_counter() - t0
        out.update(baseline_s=base_s, ratio=base_s / hhc_s)
        if h_ref is not None:
            out["baseline_max_dev_m"] = float(
                np.max(np.abs(np.asarray(resp.outputs).ravel() - h_ref))
            )
    return out


# --- case c ---------------------------------------------------------------------------------
def case_c(n_runs: int, check_reference: bool, duration_s: float = DURATION_S) -> dict:
    speed = 2.0
    travel = Travel.from_machine(MACHINE, speed)  # tires on the terrain too: it drives the body
    length = speed * duration_s + 10.0
    t0 = time.perf_counter()
    terrains = [iso8608_profile("C", length, seed=i) for i in range(n_runs)]
    terrain_s = time.perf_counter() - t0
    plant = NonlinearPlant(MACHINE)
    loop = prepare(
        plant,
        ControllerConfig.pi(KP, KI, dead_zone_m=B_DEAD_ZONE_M),
        B_ACT,
        step=StepConfig(duration_s=duration_s, dt_s=DT_S),
    )
    loop.run_batch(terrains[:2], travel)  # warm-up / compile
    t0 = time.perf_counter()
    batch = loop.run_batch(terrains, travel)
    batch_s = time.perf_counter() - t0
    out = {
        "runs_per_s": n_runs / batch_s,
        "n_runs": n_runs,
        "batch_s": batch_s,
        "terrain_generation_s": terrain_s,
        "diverged_runs": int(batch.diverged.sum()),
        "median_rms_error_m": float(np.median(batch.metrics[:, 0])),
    }
    if check_reference:
        single = loop.run(None, terrains[0], travel)
        g = single
        h_ref = _b_reference(
            plant.set_point_m,
            duration_s,
            reference=lambda s: plant.set_point_m,
            ground=lambda s: float(terrains[0].elevation_m(travel.positions_m(s)[0])),
            tires=(np.asarray(g.ground_front_m), np.asarray(g.ground_rear_m)),
        )
        out["max_dev_m"] = float(np.max(np.abs(single.h_m - h_ref)))
        out["run0_matches_batch"] = bool(
            np.allclose(batch.metrics[0], list(single.metrics.__dict__.values()))
        )
    return out


def machine() -> dict:
    """Facts of the machine the numbers were measured on."""
    return {
        "numba_threads": numba_threads(),
        "cpu_count": os.cpu_count(),
        "usable_cpus": len(os.sched_getaffinity(0))
        if hasattr(os, "sched_getaffinity")
        else os.cpu_count(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numpy": np.__version__,
        "control": control.__version__,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="100 batch runs, no (b) baseline")
    parser.add_argument("--repeats", type=int, default=21)
    args = parser.parse_args(argv)
    result = {
        "a": case_a(args.repeats),
        "b": case_b(args.repeats, run_baseline=not args.quick, check_reference=not args.quick),
        "c": case_c(100 if args.quick else 1000, check_reference=not args.quick),
        "settings": {
            "duration_s": DURATION_S,
            "dt_s": DT_S,
            "delay_s": DELAY_S,
            "kp": KP,
            "ki": KI,
        },
        "machine": machine(),
    }
    json.dump(result, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
