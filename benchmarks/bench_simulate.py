"""Benchmark hhc's closed-loop engine at equal accuracy against baselines; prints one JSON object.

Every method's result is measured against the **continuous** loop: the method of steps
with scipy ``solve_ivp`` (DOP853, rtol 1e-12 linear / 1e-10 nonlinear), restarted at
every corner and delayed corner and at every saturation crossing
(:mod:`hhc.sim.reference`). For each method and each accuracy (max |h - h_ref| <= 1e-4 m
and <= 1e-6 m over 60 s) the benchmark finds the cheapest setting that reaches it (hhc:
the largest step of a list; Pade: the lowest order; solve_ivp: the loosest rtol) and
times one run with it. A method that never reaches it reports the best it reached.

a. Eq. (20), the PI of Eq. (30), exact 0.3 s delay, block terrain under the header
   (0.15 m trapezoids, 1 m ramps, 3 m tops, 15 m apart, at 2 m/s; reference 0.2 m).
   Baselines: python-control ``forced_response`` on the closed loop with a Pade delay;
   ``input_output_response`` on a ``NonlinearIOSystem`` of the same loop (Pade delay)
   with the right-hand side in Python and compiled (numba); ``solve_ivp`` method of steps.
b. The nonlinear loop: multibody model (Eqs. 1-16) from the 0.2 m equilibrium, Eq. (22)
   valve, current limit 1.5 A, velocity limit 0.04 m/s, valve dead band 0.02 A, the PI of
   Eq. (30), 0.3 s delay; the reference ramps 0.2 m up over 1 s at t = 1 s.
   Baselines: ``input_output_response`` with the multibody right-hand side in Python
   (the kernel's ``py_func``) and compiled; ``solve_ivp`` method of steps.
c. 1000 runs of (b)'s loop over seeded ISO 8608 class C terrain (2 m/s, the tires on the
   terrain too), in one compiled batch call (numba prange), at the step ``dt_s = "auto"``
   picks for 1e-4 m on run 0's terrain (rough terrain needs a finer step than (b)'s ramp).

hhc times are medians after a warm-up run (numba compilation excluded) and include
building the loop. Usage: ``python benchmarks/bench_simulate.py [--quick]`` (``--quick``:
10 s runs, 100 batch runs, one accuracy; a smoke test, not the figures).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time

import control
import numba
import numpy as np

from hhc import paper
from hhc.models import multibody as mb
from hhc.params.machine import MachineParams
from hhc.sim import (
    ActuatorConfig,
    AutoStep,
    ControllerConfig,
    NonlinearPlant,
    StepConfig,
    numba_threads,
    prepare,
    published,
    simulate,
)
from hhc.sim.reference import ReferenceLoop, reference_response, reference_response_nonlinear
from hhc.terrain import TrapezoidBlocks, Travel, iso8608_profile

KP, KI = paper.EQ30_KP, paper.EQ30_KI
DELAY_S = paper.DELAY_S
TOLS_M = (1e-4, 1e-6)
#: hhc's steps, largest first (each divides 10 s and 60 s); hhc's h on the common grid is its
#: dense output (SimulationResult.h_at: the cubic Hermite of h and its recorded slopes)
DT_CANDIDATES_S = (0.2, 0.125, 0.1, 0.05, 0.025, 0.01, 0.005, 0.0025, 0.002, 0.001, 0.0005)
OUT_DT_S = 0.05  # deviations are measured on this common grid (every method gives h there)
BLOCKS = TrapezoidBlocks(
    height_m=0.15, ramp_length_m=1.0, top_length_m=3.0, spacing_m=15.0, count=3, start_m=5.0
)
SPEED_M_S = 2.0
MACHINE = MachineParams()
B_ACT = ActuatorConfig(
    delay_s=DELAY_S, valve=True, current_limit_a=1.5, velocity_limit_m_s=0.04, dead_band_a=0.02
)


def _median_time(fn, repeats: int) -> tuple[float, object]:
    out = fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def _timed(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def _grid(duration_s: float) -> np.ndarray:
    return np.arange(int(round(duration_s / OUT_DT_S)) + 1) * OUT_DT_S


def _dev(h: np.ndarray, h_ref: np.ndarray) -> float:
    h = np.asarray(h, dtype=float).ravel()
    return float(np.max(np.abs(h - h_ref))) if np.all(np.isfinite(h)) else math.inf


def _search(settings, run, tol: float, h_ref: np.ndarray) -> dict:
    """The first setting (cheapest first) whose run reaches ``tol``; else the best."""
    best = None
    for s in settings:
        try:
            t, h = _timed(lambda s=s: run(s))
            d = _dev(h, h_ref)
        except Exception as err:  # a setting the method cannot run
            d, t = math.inf, math.nan
            print(f"  {s!r}: {type(err).__name__}: {err}"[:200], file=sys.stderr)
        entry = {"setting": s, "time_s": t, "max_dev_m": d, "reached": d <= tol}
        if entry["reached"]:
            return entry
        if best is None or d < best["max_dev_m"]:
            best = entry
    return best


# --- the Pade loop as python-control objects -----------------------------------------------
def _pade_ss(order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    d = control.ss(control.tf(*control.pade(DELAY_S, order)))
    return np.asarray(d.A), np.asarray(d.B)[:, 0], np.asarray(d.C)[0], float(d.D[0, 0])


# --- case a --------------------------------------------------------------------------------
def _a_rhs(t, x, u, aa, bb, cc, ad, bd, cd, dd, kp, ki):
    """The (a) loop's right-hand side: plant, PI integrator, Pade states (u = z_h)."""
    n = aa.shape[0]
    xp, xi, xd = x[:n], x[n], x[n + 1 :]
    e = u[0] - cc @ xp  # 0.2 - h = z_h - h_abs
    v = kp * e + xi
    v_del = cd @ xd + dd * v
    return np.concatenate((aa @ xp + bb * v_del, np.array([ki * e]), ad @ xd + bd * v))


_a_rhs_compiled = numba.njit(_a_rhs)


def _a_ground(t):
    return BLOCKS.elevation_m(SPEED_M_S * np.asarray(t))


A_CORNERS_S = tuple(
    (5.0 + 15.0 * i + x) / SPEED_M_S for i in range(3) for x in (0.0, 1.0, 4.0, 5.0)
)


def case_a(repeats: int, duration_s: float, tols: tuple[float, ...]) -> dict:
    plant = published()
    travel = Travel(SPEED_M_S, header_only=True)
    grid = _grid(duration_s)

    def steps(rtol: float) -> np.ndarray:
        return reference_response(
            plant.a,
            plant.b,
            plant.c,
            ReferenceLoop(kp=KP, ki=KI, delay_s=DELAY_S),
            duration_s,
            lambda t: 0.2,
            lambda t: float(_a_ground(t)),
            t_eval=grid,
            corners_s=A_CORNERS_S,
            rtol=rtol,
            atol=rtol * 1e-3,
        )[1]

    h_ref = steps(1e-12)  # the continuous loop (the reference's own tolerances)
    ctrl = ControllerConfig.pi(KP, KI)
    act = ActuatorConfig(delay_s=DELAY_S)

    def hhc(dt: float) -> np.ndarray:
        step = StepConfig(duration_s=duration_s, dt_s=dt)
        res = prepare(plant, ctrl, act, step=step).run(0.2, BLOCKS, travel)
        return res.h_at(grid)

    # the closed loop h_abs = T z_h (reference minus datum is 0), h = 0.2 + h_abs - z_h
    plant_tf = control.tf(plant.to_control())
    t_fine = np.arange(int(round(duration_s / 1e-3)) + 1) * 1e-3
    z_fine = _a_ground(t_fine)
    every = int(round(OUT_DT_S / 1e-3))

    def forced(order: int) -> np.ndarray:
        pade = control.tf(*control.pade(DELAY_S, order))
        loop = control.tf([KP, KI], [1.0, 0.0]) * pade * plant_tf
        t_cl = control.feedback(loop, 1)
        y = control.forced_response(t_cl, t_fine, z_fine).outputs
        return (0.2 + np.asarray(y).ravel() - z_fine)[::every]

    a, b, c = plant.a, plant.b[:, 0], plant.c[0]
    n = a.shape[0]

    def iosys(order: int, compiled: bool):
        ad, bd, cd, dd = _pade_ss(order)
        nd = ad.shape[0]

        fn = _a_rhs_compiled if compiled else _a_rhs
        args = (a, b, c, ad, bd, cd, dd, KP, KI)
        sys_ = control.nlsys(
            lambda t, x, u, params: fn(t, x, u, *args),
            lambda t, x, u, params: np.array([c @ x[:n]]),
            states=n + 1 + nd,
            inputs=1,
            outputs=1,
        )
        return sys_

    def iorun(order: int, compiled: bool) -> np.ndarray:
        sys_ = iosys(order, compiled)
        z = _a_ground(grid)
        resp = control.input_output_response(
            sys_, grid, z, t_eval=grid, solve_ivp_kwargs={"rtol": 1e-9, "atol": 1e-12}
        )
        return 0.2 + np.asarray(resp.outputs).ravel() - z

    iosys(2, True)  # compile the numba right-hand side once
    return _case(
        repeats,
        tols,
        h_ref,
        hhc,
        {
            "forced_response_pade": (range(1, 13), forced),
            "input_output_response_python_rhs": (range(1, 13), lambda o: iorun(o, False)),
            "input_output_response_compiled_rhs": (range(1, 13), lambda o: iorun(o, True)),
            "solve_ivp_method_of_steps": ((1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9), steps),
        },
    )


def _case(repeats, tols, h_ref, hhc, baselines: dict) -> dict:
    """Per accuracy: hhc's largest step that reaches it (timed as the median of
    ``repeats``), each baseline's cheapest setting, the ratios."""
    out = {}
    for tol in tols:
        found = _search(DT_CANDIDATES_S, hhc, tol, h_ref)
        hhc_s, h = _median_time(lambda f=found: hhc(f["setting"]), repeats)
        rows = []
        for name, (settings, run) in baselines.items():
            r = _search(settings, run, tol, h_ref)
            rows.append(
                {
                    "name": name,
                    "setting": r["setting"],
                    "time_s": r["time_s"],
                    "max_dev_m": r["max_dev_m"],
                    "reached": bool(r["reached"]),
                }
            )
        reached = [r["time_s"] for r in rows if r["reached"]]
        io_py = [r for r in rows if r["name"] == "input_output_response_python_rhs"]
        n_steps = int(round((h_ref.size - 1) * OUT_DT_S / found["setting"]))
        out[f"{tol:g}"] = {
            "tol_m": tol,
            "hhc_s": hhc_s,
            "hhc_dt_s": found["setting"],
            "hhc_n_steps": n_steps,
            "hhc_us_per_step": hhc_s / n_steps * 1e6,  # prepare and run, per step
            "hhc_max_dev_m": _dev(h, h_ref),
            "hhc_reached": bool(found["reached"]),
            "baselines": rows,
            "ratio_fastest": min(reached) / hhc_s if reached else None,
            "ratio_iosys_python": io_py[0]["time_s"] / hhc_s if io_py else None,
        }
    first = out[f"{tols[0]:g}"]
    return {**first, "by_tol": out}


# --- case b --------------------------------------------------------------------------------
def _b_ref(set_point_m: float):
    return lambda t: set_point_m + 0.2 * np.clip(np.asarray(t) - 1.0, 0.0, 1.0)


B_CORNERS_S = (1.0, 2.0)


def _b_loop(period_s: float = 0.0) -> ReferenceLoop:
    return ReferenceLoop.with_actuator(B_ACT, kp=KP, ki=KI, period_s=period_s)


def _b_iosys(x0_plant: np.ndarray, order: int, rhs_kernel):
    """The (b) loop as one python-control ``NonlinearIOSystem``: continuous PI, current
    limit, dead band, velocity limit, Pade delay, Eq. (22) valve, multibody model."""
    packed = mb.pack_params(MACHINE)
    ad, bd, cd, dd = _pade_ss(order)
    nd = ad.shape[0]
    w, zeta = B_ACT.valve_omega_rad_s, B_ACT.valve_damping
    kh, ilim, db, vlim = (
        B_ACT.k_hydr_m_s_A,
        B_ACT.current_limit_a,
        B_ACT.dead_band_a,
        B_ACT.velocity_limit_m_s,
    )
    u_plant = np.zeros(7)
    tip = mb.tip_height_scalar
    ip = 3 + nd
    nan = np.full(x0_plant.size + ip, np.nan)

    def updfcn(t, x, u, params):
        try:
            xi, xd, q, qd, xp = x[0], x[1 : 1 + nd], x[1 + nd], x[2 + nd], x[ip:]
            e = u[0] - tip(xp[0], xp[1], xp[2], packed)
            uc = KP * e + xi
            cur = max(-ilim, min(ilim, uc / kh))
            flow = 0.0 if abs(cur) <= db else cur - math.copysign(db, cur)
            v = max(-vlim, min(vlim, kh * flow))
            saturated = abs(uc / kh) > ilim or abs(kh * cur) > vlim
            dxi = 0.0 if (saturated and e * uc > 0) else KI * e
            v_delayed = cd @ xd + dd * v
            u_plant[0] = q
            return np.concatenate(
                (
                    [dxi],
                    ad @ xd + bd * v,
                    [qd, w * w * (v_delayed - q) - 2 * zeta * w * qd],
                    rhs_kernel(xp, u_plant, packed),
                )
            )
        except ZeroDivisionError:
            return nan  # a rejected trial step left the linkage's geometry

    def outfcn(t, x, u, params):
        return np.array([tip(x[ip], x[ip + 1], x[ip + 2], packed)])

    x0 = np.concatenate([np.zeros(1 + nd + 2), x0_plant])
    sys_ = control.nlsys(updfcn, outfcn, states=x0.size, inputs=["r"], outputs=["h"])
    return sys_, x0


def case_b(repeats: int, duration_s: float, tols: tuple[float, ...]) -> dict:
    plant = NonlinearPlant(MACHINE)
    ref = _b_ref(plant.set_point_m)
    grid = _grid(duration_s)

    def steps(rtol: float) -> np.ndarray:
        return reference_response_nonlinear(
            MACHINE,
            _b_loop(),
            duration_s,
            lambda s: float(ref(s)),
            t_eval=grid,
            corners_s=B_CORNERS_S,
            rtol=rtol,
            atol=rtol * 1e-2,
        )[1]

    h_ref = steps(1e-10)  # the continuous loop (the reference's own tolerances)
    ctrl = ControllerConfig.pi(KP, KI)

    def hhc(dt: float) -> np.ndarray:
        step = StepConfig(duration_s=duration_s, dt_s=dt)
        res = prepare(plant, ctrl, B_ACT, step=step).run(reference_m=ref)
        return res.h_at(grid) if not res.diverged else [math.inf]

    x0 = plant.equilibrium.state

    def iorun(order: int, compiled: bool) -> np.ndarray:
        kern = mb.velocity_rhs_kernel if compiled else mb.velocity_rhs_kernel.py_func
        sys_, z0 = _b_iosys(x0, order, kern)
        resp = control.input_output_response(
            sys_, grid, ref(grid), X0=z0, t_eval=grid, solve_ivp_kwargs={"rtol": 1e-9}
        )
        return np.asarray(resp.outputs).ravel() - 0.0

    return _case(
        repeats,
        tols,
        h_ref,
        hhc,
        {
            "input_output_response_python_rhs": (range(2, 11, 2), lambda o: iorun(o, False)),
            "input_output_response_compiled_rhs": (range(2, 11, 2), lambda o: iorun(o, True)),
            "solve_ivp_method_of_steps": ((1e-4, 1e-5, 1e-6, 1e-7, 1e-8), steps),
        },
    )


# --- case c --------------------------------------------------------------------------------
def case_c(n_runs: int, duration_s: float) -> dict:
    travel = Travel.from_machine(MACHINE, SPEED_M_S)
    length = SPEED_M_S * duration_s + 10.0
    t0 = time.perf_counter()
    terrains = [iso8608_profile("C", length, seed=i) for i in range(n_runs)]
    terrain_s = time.perf_counter() - t0
    plant = NonlinearPlant(MACHINE)
    choice = simulate(
        plant,
        ControllerConfig.pi(KP, KI),
        B_ACT,
        step=AutoStep(duration_s, tol_m=TOLS_M[0]),
        terrain=terrains[0],
        travel=travel,
    ).step_choice
    dt_s = choice.dt_s
    loop = prepare(
        plant,
        ControllerConfig.pi(KP, KI),
        B_ACT,
        step=StepConfig(duration_s=duration_s, dt_s=dt_s),
    )
    loop.run_batch(terrains[:2], travel)  # warm-up / compile
    t0 = time.perf_counter()
    batch = loop.run_batch(terrains, travel)
    batch_s = time.perf_counter() - t0
    single = loop.run(None, terrains[0], travel)
    return {
        "runs_per_s": n_runs / batch_s,
        "us_per_step": batch_s / (n_runs * round(duration_s / dt_s)) * 1e6,  # wall, all threads
        "n_runs": n_runs,
        "dt_s": dt_s,
        "dt_error_estimate_m": choice.error_estimate_m,
        "batch_s": batch_s,
        "terrain_generation_s": terrain_s,
        "diverged_runs": int(batch.diverged.sum()),
        "median_rms_error_m": float(np.median(batch.metrics[:, 0])),
        "run0_matches_batch": bool(
            np.allclose(batch.metrics[0], list(single.metrics.__dict__.values()))
        ),
    }


def startup() -> dict:
    """Wall time of ``hhc --help`` and of ``hhc limits --json`` (second run: warm cache)."""
    exe = [sys.executable, "-c", "import sys; from hhc.cli import main; sys.exit(main())"]

    def run(args: list[str]) -> float:
        t0 = time.perf_counter()
        subprocess.run(exe + args, capture_output=True, check=True)
        return time.perf_counter() - t0

    run(["--help"])
    help_s = min(run(["--help"]) for _ in range(3))
    import tempfile

    with tempfile.TemporaryDirectory() as out:
        run(["limits", "--json", "--out", out])
        limits_s = run(["limits", "--json", "--out", out])
    return {"help_s": help_s, "limits_json_s": limits_s}


def machine() -> dict:
    """Facts of the machine the numbers were measured on."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {
        "numba_threads": numba_threads(),
        "cpu_count": os.cpu_count(),
        "usable_cpus": len(os.sched_getaffinity(0))
        if hasattr(os, "sched_getaffinity")
        else os.cpu_count(),
        "load_average_1_5_15": list(load) if load else None,
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numpy": np.__version__,
        "control": control.__version__,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 s runs, 100 batch runs")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    duration = 10.0 if args.quick else 60.0
    tols = TOLS_M[:1] if args.quick else TOLS_M
    a = case_a(args.repeats, duration, tols)
    b = case_b(args.repeats, duration, tols)
    result = {
        "a": a,
        "b": b,
        "c": case_c(100 if args.quick else 1000, duration),
        "startup": startup(),
        "settings": {"duration_s": duration, "delay_s": DELAY_S, "kp": KP, "ki": KI},
        "machine": machine(),
    }
    json.dump(result, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
