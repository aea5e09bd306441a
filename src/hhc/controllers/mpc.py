"""Preview model predictive control (``mpc-preview``): the preview and the cylinder's limits together.

The look-ahead feedforward of :mod:`hhc.controllers.lookahead` shapes the previewed ground
through a plant inverse; where the cylinder's velocity limit binds, its command saturates
and the header lags. A controller that sees the ground seconds ahead can start moving
earlier instead. :class:`PreviewMpc` is a linear MPC on the delayed design model:

- model: the design transfer function P(s) (cylinder velocity -> height), realised and
  sampled with a zero-order hold; the transport delay T is exact: the commands issued in the
  last T are in a buffer, so the state at t + T is known at t (x(t + T) = Phi x(t) + Psi buf);
- horizon: the delay plus ``preview_s``, on a grid of ``step_s`` (the command is held over
  each step: move blocking, N = preview_s / step_s decision variables);
- cost: sum_i (y_i - r_i)^2 + ``rate_weight_s2`` sum_j (u_j - u_{j-1})^2 (height error at
  every grid point; command rate per step, the first against the last command issued);
- constraints: |u_j| <= the velocity limit and the cylinder stroke within its range
  (the stroke integrates the commands);
- solved with OSQP at every controller period, warm-started from the previous solution
  (the QP's matrices are fixed; only q and the stroke bounds change, so it is set up once);
- a plan is used only when OSQP reports it solved: an unconverged ADMM iterate (an
  iteration budget reached, an inaccurate or infeasible QP) can break the velocity limit
  it was meant to keep (a budget of 25 iterations gave 30.6 mm/s against a 30 mm/s limit,
  of 5 iterations 41 mm/s). Otherwise the last solved plan goes on (the command it planned
  for this instant; it kept the limits), and past its end the command rests at 0 (the
  feedback alone acts); :attr:`MpcRun.n_unsolved` counts those samples.

``constrained = False`` gives the unconstrained LQ-preview controller of the same cost,
u = -H^-1 g (one matrix-vector product): the check that the QP solves the same problem
(where no constraint binds, both give the same command).

How it runs: the MPC is the feedforward part of a two-degree-of-freedom loop.
Its state is its own model's, driven by the commands it issued; the feedback on the
measured height is the PI of Eq. (30), as for the look-ahead designs, and corrects what the
model does not know. So :meth:`PreviewMpc.run` steps the MPC over the controller samples
before the simulation, and the engine adds its commands like any feedforward. Closing the
MPC itself on the measured state (an observer on the height sensor) needs a per-sample
stepping hook in the engine, which it does not have yet.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import control
import numpy as np
import osqp
from scipy import sparse

from hhc.controllers.registry import design_entry
from hhc.errors import check_number
from hhc.sim.plant import LinearPlant, actuated, discretize

__all__ = ["MpcSettings", "PreviewMpc", "MpcRun"]

#: The defaults' one home is the registry entry of ``mpc-preview``.
_DEFAULTS = design_entry("mpc-preview").defaults


@dataclass(frozen=True)
class MpcSettings:
    """Tuning of :class:`PreviewMpc` (all chosen; see the module docstring).

    Attributes
    ----------
    period_s : controller (ECU) period the QP is solved at, s: 0.01 s, the 100 Hz of the
        height sensor and the other sampled designs.
    step_s : prediction grid (move-blocking step), s: 0.05 s, a tenth of the 0.5 s the
        hydraulics need to move the header through its 1.4 Hz pitch mode.
    preview_s : horizon beyond the delay, s: 1.0 s, within what a sensor 3 m ahead shows
        at 2.5 m/s (1.2 s).
    rate_weight_s2 : weight on (u_j - u_{j-1})^2 against the height error squared, s^2:
        1e-2 s^2 makes a 0.1 m/s change per step cost as much as 1 cm of error at one
        grid point (a tenth of the cylinder's stroke speed per 50 ms is a hard valve move).
    velocity_share : share of the actuator's velocity limit the MPC plans with; the rest
        is the feedback's: 0.97, since the PI of Eq. (30) asks kp e = 0.148 * 0.005 m =
        0.7 mm/s at a typical 5 mm error, 2-3 % of a limit of 0.03 m/s.
    constrained : False: the unconstrained LQ-preview variant.
    """

    period_s: float = _DEFAULTS["period_s"]
    step_s: float = _DEFAULTS["step_s"]
    preview_s: float = _DEFAULTS["preview_s"]
    rate_weight_s2: float = _DEFAULTS["rate_weight_s2"]
    velocity_share: float = _DEFAULTS["velocity_share"]
    constrained: bool = _DEFAULTS["constrained"]

    def __post_init__(self) -> None:
        check_number("period_s", self.period_s, low=0.0, strict=True)
        check_number("step_s", self.step_s, low=0.0, strict=True)
        check_number("preview_s", self.preview_s, low=0.0, strict=True)
        check_number("rate_weight_s2", self.rate_weight_s2, low=0.0, strict=True)
        if not 0.0 < self.velocity_share <= 1.0:
            raise ValueError(
                f"velocity_share = {self.velocity_share!r}: expected a share in (0, 1]"
            )
        if self.preview_s < self.step_s:
            raise ValueError(
                f"preview_s = {self.preview_s!r}: expected at least step_s = {self.step_s!r} s"
            )


@dataclass(frozen=True, eq=False)
class MpcRun:
    """Commands at the controller samples (m/s), the QP solve times (s), how many
    samples had a constraint active (the command at a bound) and how many QPs OSQP did
    not report solved (the last solved plan went on instead, see the module docstring)."""

    command_m_s: np.ndarray
    solve_time_s: np.ndarray
    wall_time_s: np.ndarray
    n_bound: int
    n_unsolved: int = 0

    def solve_stats(self) -> dict[str, float]:
        """Median, 99th percentile and maximum of the solve's thread CPU time, s."""
        return _stats(self.solve_time_s)

    def wall_stats(self) -> dict[str, float]:
        """The same of the wall-clock time (includes preemption on a shared machine), s."""
        return _stats(self.wall_time_s)


def _stats(t: np.ndarray) -> dict[str, float]:
    if t.size == 0:
        return {"median_s": 0.0, "p99_s": 0.0, "max_s": 0.0, "n": 0}
    return {
        "median_s": float(np.median(t)),
        "p99_s": float(np.percentile(t, 99)),
        "max_s": float(np.max(t)),
        "n": int(t.size),
    }


class PreviewMpc:
    """The preview MPC of the module docstring for one plant, delay and controller period.

    Parameters
    ----------
    plant : cylinder velocity (m/s) -> header height (m), continuous.
    delay_s : transport delay, s (rounded to the controller period).
    period_s : controller (ECU) period, s; ``settings.step_s`` is rounded to a multiple.
    settings : :class:`MpcSettings`.
    velocity_limit_m_s : the actuator's velocity limit (inf: none).
    stroke_m : (lowest, highest) cylinder stroke from the starting length, m.
    max_iter : OSQP's iteration budget per solve (an ECU's real-time budget; a solve that
        reaches it is not used, see the module docstring).
    """

    def __init__(
        self,
        plant: control.TransferFunction,
        delay_s: float,
        period_s: float,
        settings: MpcSettings,
        velocity_limit_m_s: float = math.inf,
        stroke_m: tuple[float, float] = (-math.inf, math.inf),
        max_iter: int = 4000,
    ) -> None:
        check_number("period_s", period_s, low=0.0, strict=True)
        if max_iter < 1:
            raise ValueError(f"max_iter = {max_iter!r}: expected at least 1 iteration")
        check_number("delay_s", delay_s, low=0.0)
        self.settings = settings
        self.period_s = period_s
        self.block = max(1, round(settings.step_s / period_s))
        self.n_delay = round(delay_s / period_s)
        self.n = max(1, math.ceil(settings.preview_s / (self.block * period_s)))
        model = actuated(LinearPlant.from_control(plant, name="mpc model"))
        c = model.c_out[:1]
        nx = model.n_states
        # exact ZOH at the controller period and at the prediction step
        self.a_ts, self.b_ts, _ = discretize(model, period_s)
        a_d, b_d, _ = discretize(model, self.block * period_s)
        # x(k + nd) = Phi x(k) + Psi buf, buf[0] the oldest command still in the delay line
        self.phi = np.linalg.matrix_power(self.a_ts, self.n_delay)
        self.psi = np.zeros((nx, self.n_delay))
        for j in range(self.n_delay):
            self.psi[:, j] = (np.linalg.matrix_power(self.a_ts, self.n_delay - 1 - j) @ self.b_ts)[
                :, 0
            ]
        n = self.n
        # y_i (i = 1..N) = C A^i x0 + sum_{j < i} C A^(i-1-j) B u_j
        powers = [np.eye(nx)]
        for _ in range(n):
            powers.append(a_d @ powers[-1])
        self.f = np.vstack([c @ powers[i] for i in range(1, n + 1)])
        g = np.zeros((n, n))
        for i in range(1, n + 1):
            for j in range(i):
                g[i - 1, j] = (c @ powers[i - 1 - j] @ b_d).item()
        self.g = g
        # rate: D u - e0 u_last, with D the first difference
        d = np.eye(n) - np.eye(n, k=-1)
        w = settings.rate_weight_s2
        self.hessian = g.T @ g + w * d.T @ d
        self._w = w
        self._d0 = d.T[:, 0]  # D^T e0
        self.h_inv = np.linalg.inv(self.hessian)
        self.v_lim = settings.velocity_share * velocity_limit_m_s
        self.stroke = stroke_m
        self.step_s = self.block * period_s
        self._cum = np.tril(np.ones((n, n))) * self.step_s  # stroke after each step
        self._qp: osqp.OSQP | None = None
        self._has_stroke = False
        self._vl = math.inf
        if settings.constrained:
            rows = [sparse.eye(n)]
            if math.isfinite(stroke_m[0]) or math.isfinite(stroke_m[1]):
                rows.append(sparse.csc_matrix(self._cum))
            self._a_con = sparse.vstack(rows, format="csc")
            self._has_stroke = len(rows) > 1
            qp = osqp.OSQP()
            vl = self.v_lim if math.isfinite(self.v_lim) else 1e20
            lo, hi = self._bounds(0.0, vl)
            qp.setup(
                sparse.triu(sparse.csc_matrix(self.hessian), format="csc"),
                np.zeros(n),
                self._a_con,
                lo,
                hi,
                warm_starting=True,
                verbose=False,
                eps_abs=1e-7,
                eps_rel=1e-6,
                polishing=False,
                max_iter=max_iter,
            )
            self._qp = qp
            self._vl = vl

    def _bounds(self, stroke_now_m: float, vl: float) -> tuple[np.ndarray, np.ndarray]:
        lo = [np.full(self.n, -vl)]
        hi = [np.full(self.n, vl)]
        if self._has_stroke:
            s_lo, s_hi = self.stroke
            lo.append(np.full(self.n, max(s_lo - stroke_now_m, -1e20)))
            hi.append(np.full(self.n, min(s_hi - stroke_now_m, 1e20)))
        return np.concatenate(lo), np.concatenate(hi)

    def run(self, targets_m: np.ndarray) -> MpcRun:
        """Step the MPC over the controller samples: ``targets_m[k, i]`` is the height
        (deviation from the start, m) wanted at t_k + T + (i + 1) step_s, as the preview
        knows it at t_k. Returns the command at every controller sample."""
        r_all = np.asarray(targets_m, dtype=float)
        n_k = r_all.shape[0]
        if r_all.shape[1] != self.n:
            raise ValueError(f"targets have {r_all.shape[1]} columns; expected {self.n}")
        nx = self.a_ts.shape[0]
        x = np.zeros(nx)
        buf = np.zeros(self.n_delay)
        u_last = 0.0
        stroke = 0.0  # the commanded stroke so far, m
        out = np.zeros(n_k)
        times = np.zeros(n_k)
        walls = np.zeros(n_k)
        n_bound = 0
        n_unsolved = 0
        plan: np.ndarray | None = None  # the last solved plan and the sample it was solved at
        k_plan = 0
        for k in range(n_k):
            tic, cpu = time.perf_counter(), time.thread_time()
            x_t = self.phi @ x + self.psi @ buf if self.n_delay else x
            grad = self.g.T @ (self.f @ x_t - r_all[k]) - self._w * self._d0 * u_last
            if self._qp is None:
                u0 = -float(self.h_inv[0] @ grad)
            else:
                # the stroke the commands in the delay line will still add, then the plan's
                stroke_future = stroke + self.period_s * float(buf.sum())
                lo, hi = self._bounds(stroke_future, self._vl)
                self._qp.update(q=grad, l=lo, u=hi)
                if plan is not None:
                    # the last solved plan (a controller period or more old, on a grid of
                    # block periods: still near)
                    self._qp.warm_start(x=plan)
                res = self._qp.solve(raise_error=False)
                if (
                    res.info.status_val == osqp.SolverStatus.OSQP_SOLVED
                    and res.x is not None
                    and np.all(np.isfinite(res.x))
                ):
                    plan, k_plan = np.array(res.x, dtype=float), k
                    u0 = float(plan[0])
                else:
                    # not solved: the last solved plan goes on, past its end the command rests
                    n_unsolved += 1
                    j = (k - k_plan) // self.block
                    u0 = float(plan[j]) if plan is not None and j < self.n else 0.0
            times[k] = time.thread_time() - cpu
            walls[k] = time.perf_counter() - tic
            if math.isfinite(self.v_lim) and abs(u0) >= self.v_lim * (1 - 1e-3):
                n_bound += 1
            out[k] = u0
            # advance the model: the command issued nd samples ago reaches the plant
            applied = buf[0] if self.n_delay else u0
            x = self.a_ts @ x + self.b_ts[:, 0] * applied
            if self.n_delay:
                buf[:-1] = buf[1:]
                buf[-1] = u0
            stroke += self.period_s * applied
            u_last = u0
        return MpcRun(out, times, walls, n_bound, n_unsolved)
