"""Results of closed-loop runs: labelled time series and the metrics of Section V's tests.

A :class:`SimulationResult` holds the series of one run (Fig. 7 step responses, Fig. 15
block tracking) and computes the metrics used to compare runs: RMS and maximum height
error, share of distance outside a +-band, ground strikes (header tip below ground) with
their times and distances, peak cylinder velocity and valve effort. A diverged run is
truncated at the divergence and flagged; it never carries NaN columns.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from hhc.sim import kernel

if TYPE_CHECKING:
    from hhc.sim.step_size import StepChoice

__all__ = ["SimulationResult", "RunMetrics", "Strikes", "BatchResult"]


@dataclass(frozen=True)
class RunMetrics:
    """Scalar metrics of a run (or of a window of it)."""

    rms_error_m: float
    max_abs_error_m: float
    share_outside_band: float
    ground_strikes: int
    min_height_m: float
    peak_l_c_dot_m_s: float
    valve_effort_a_s: float
    rms_current_a: float
    valve_reversals: int

    @classmethod
    def from_array(cls, values: np.ndarray) -> RunMetrics:
        d: dict[str, Any] = dict(zip(kernel.METRIC_NAMES, (float(v) for v in values), strict=False))
        d["ground_strikes"] = int(d["ground_strikes"])
        d["valve_reversals"] = int(d["valve_reversals"])
        return cls(**d)


@dataclass(frozen=True, eq=False)
class Strikes:
    """Ground strikes: the times (s) and header-tip distances (m) where h goes below 0."""

    t_s: np.ndarray
    x_m: np.ndarray

    @property
    def count(self) -> int:
        return int(self.t_s.size)


_SERIES = (
    "t_s",
    "h_m",
    "h_ref_m",
    "ground_m",
    "error_m",
    "h_measured_m",
    "l_c_dot_cmd_m_s",
    "l_c_dot_m_s",
    "current_a",
    "x_header_m",
    "ground_front_m",
    "ground_rear_m",
    "h_dot_m_s",
    "h_dot_before_m_s",
)
#: Series only some runs have: the nonlinear plant's body, the IMU of a two-input lti controller.
_OPTIONAL_SERIES = ("theta_rad", "heave_m", "w_abs_measured_m_s")


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """One closed-loop run, sampled at t = k dt.

    Attributes
    ----------
    t_s : time, s.
    h_m : header tip height above the ground under it, m.
    h_ref_m : reference height above ground, m.
    ground_m : ground elevation under the header tip, m.
    error_m : h_ref_m - h_m, m.
    h_measured_m : what the controller saw (sampled, noisy, filtered), m.
    l_c_dot_cmd_m_s : velocity command after current limit, dead band and velocity limit
        (before the delay), m/s.
    l_c_dot_m_s : actual cylinder velocity (after delay and valve), m/s.
    current_a : valve current command after the current limit, A.
    x_header_m : header tip position along the travel, m.
    ground_front_m, ground_rear_m : ground under the tires, m (recorded; the linear
        plants of Eq. (20) and Eqs. (17)-(19) have no tire inputs).
    h_dot_m_s, h_dot_before_m_s : rate of the height above ground just after and just
        before t, m/s (they differ where the ground or the acting command has a corner or
        a jump there); the slopes of the dense output :meth:`h_at`.
    diverged : the loop left the divergence bound; the series stop there.
    diverged_at_s : time of divergence, s (None if not diverged).
    dt_s : integration step, s.
    band_m : half-width of the band for ``share_outside_band``, m.
    plant : plant label.
    theta_rad : body pitch theta, rad (nonlinear plant only, else None).
    heave_m : body heave v, m (nonlinear plant only, else None).
    w_abs_measured_m_s : measured absolute vertical velocity of the header tip (sampled,
        noisy), what a two-input lti controller saw, m/s (else None).
    step_choice : how ``dt_s`` was chosen from a tolerance (``dt_s = "auto"``: the
        :class:`~hhc.sim.step_size.StepChoice` with the step, the error estimate and the
        tolerance), or None for a fixed step.

    Examples
    --------
    >>> import hhc
    >>> from hhc.sim import ControllerConfig, StepConfig
    >>> res = hhc.simulate("published", ControllerConfig(), step=StepConfig(5.0),
    ...                    reference_m=lambda t: 0.1 * (t >= 1.0))
    >>> float(res.t_s[-1]), res.diverged, res.metrics.rms_error_m > 0
    (5.0, False, True)
    """

    t_s: np.ndarray
    h_m: np.ndarray
    h_ref_m: np.ndarray
    ground_m: np.ndarray
    error_m: np.ndarray
    h_measured_m: np.ndarray
    l_c_dot_cmd_m_s: np.ndarray
    l_c_dot_m_s: np.ndarray
    current_a: np.ndarray
    x_header_m: np.ndarray
    ground_front_m: np.ndarray
    ground_rear_m: np.ndarray
    h_dot_m_s: np.ndarray
    h_dot_before_m_s: np.ndarray
    diverged: bool
    diverged_at_s: float | None
    dt_s: float
    band_m: float
    plant: str = ""
    theta_rad: np.ndarray | None = None
    heave_m: np.ndarray | None = None
    w_abs_measured_m_s: np.ndarray | None = None
    step_choice: StepChoice | None = None

    def __post_init__(self) -> None:
        for name in self._series_names():
            arr = getattr(self, name)
            arr.setflags(write=False)

    def _series_names(self) -> tuple[str, ...]:
        return _SERIES + tuple(name for name in _OPTIONAL_SERIES if getattr(self, name) is not None)

    def plot(self, label: str = "run", fig: Any = None) -> Any:
        """Target, header height, error and cylinder velocity against time
        (:func:`hhc.plotting.simulation.plot_runs`); returns the matplotlib ``Figure``.

        Examples
        --------
        >>> import hhc
        >>> from hhc.sim import ControllerConfig, StepConfig
        >>> res = hhc.simulate("published", ControllerConfig(), step=StepConfig(1.0), reference_m=0.1)
        >>> type(res.plot()).__name__
        'Figure'
        """
        from hhc.plotting.simulation import plot_runs

        return plot_runs([(label, self)], fig)

    def to_dataframe(self) -> Any:
        """The series as a pandas DataFrame indexed by time (``time_s``), one column per
        series (``t_s`` included, so ``to_csv(index=False)`` keeps the time).

        Examples
        --------
        >>> import hhc
        >>> from hhc.sim import ControllerConfig, StepConfig
        >>> res = hhc.simulate("published", ControllerConfig(), step=StepConfig(2.0), reference_m=0.1)
        >>> df = res.to_dataframe()
        >>> df.index.name, float(df.index[-1]), "h_m" in df.columns
        ('time_s', 2.0, True)
        """
        import pandas as pd

        data = {name: getattr(self, name) for name in self._series_names()}
        return pd.DataFrame(data, index=pd.Index(self.t_s, name="time_s"))

    def to_time_response(self) -> Any:
        """The run as python-control ``TimeResponseData`` (``control.time_response_plot``
        works on it): outputs header height, measured height, error and cylinder velocity;
        inputs the height reference and the ground under the header.

        Examples
        --------
        >>> import control, hhc
        >>> from hhc.sim import ControllerConfig, StepConfig
        >>> res = hhc.simulate("published", ControllerConfig(), step=StepConfig(2.0), reference_m=0.1)
        >>> data = res.to_time_response()
        >>> data.output_labels[0], data.outputs.shape
        ('h_m', (4, 2001))
        >>> lines = control.time_response_plot(data)
        """
        import control

        outputs = ("h_m", "h_measured_m", "error_m", "l_c_dot_m_s")
        inputs = ("h_ref_m", "ground_m")
        return control.TimeResponseData(
            self.t_s,
            np.array([getattr(self, n) for n in outputs]),
            inputs=np.array([getattr(self, n) for n in inputs]),
            output_labels=list(outputs),
            input_labels=list(inputs),
            title=f"closed loop, {self.plant}" if self.plant else "closed loop",
            sysname=self.plant or "hhc",
        )

    def h_at(self, t_s: Any) -> np.ndarray:
        """The height above ground (m) at any times in [0, t_end]: the dense output.

        Between samples t_k and t_k+1 it is the cubic Hermite interpolant of h with the
        recorded one-sided slopes (:attr:`h_dot_m_s` at t_k, :attr:`h_dot_before_m_s` at
        t_k+1): 4th-order accurate like the integrator, so a coarse step still gives h at a
        logger's or a reference's times (at a sample it is the sample itself).

        Examples
        --------
        >>> import hhc
        >>> from hhc.sim import ControllerConfig, StepConfig
        >>> res = hhc.simulate("published", ControllerConfig(), step=StepConfig(2.0, dt_s=0.1),
        ...                    reference_m=0.1)
        >>> bool(abs(res.h_at([0.5])[0] - res.h_m[5]) < 1e-15)
        True
        """
        from hhc.errors import InputError

        t = np.asarray(t_s, dtype=np.float64)
        flat = np.ascontiguousarray(t.ravel())
        out = np.empty(flat.size)
        bad = kernel.dense_output(
            flat, float(self.dt_s), self.h_m, self.h_dot_m_s, self.h_dot_before_m_s, out
        )
        if bad >= 0:
            raise InputError(
                f"t_s = {flat[bad]!r}: expected finite times in [0, {float(self.t_s[-1]):g}] s "
                "(the run's span)"
            )
        return out.reshape(t.shape)

    def _packed(self) -> np.ndarray:
        out = np.empty((kernel.N_CHANNELS, self.t_s.size))
        out[kernel.CH_H] = self.h_m
        out[kernel.CH_H_REF] = self.h_ref_m
        out[kernel.CH_GROUND] = self.ground_m
        out[kernel.CH_ERROR] = self.error_m
        out[kernel.CH_H_MEAS] = self.h_measured_m
        out[kernel.CH_V_CMD] = self.l_c_dot_cmd_m_s
        out[kernel.CH_V] = self.l_c_dot_m_s
        out[kernel.CH_CURRENT] = self.current_a
        return out

    def metrics_window(self, start_s: float = 0.0, band_m: float | None = None) -> RunMetrics:
        """Metrics of the samples at t >= ``start_s`` (same code as the batch kernel)."""
        start = int(np.searchsorted(self.t_s, start_s - 0.5 * self.dt_s))
        band = self.band_m if band_m is None else band_m
        return RunMetrics.from_array(
            kernel.loop_metrics(self._packed(), self.t_s.size, self.dt_s, band, start)
        )

    @property
    def metrics(self) -> RunMetrics:
        """Metrics over the whole run."""
        return self.metrics_window(0.0)

    @property
    def strikes(self) -> Strikes:
        """Ground strikes located in time and distance."""
        idx = kernel.strike_indices(np.ascontiguousarray(self.h_m), self.h_m.size)
        return Strikes(self.t_s[idx], self.x_header_m[idx])

    def valve_reversals(self, after_s: float = 0.0) -> int:
        """Sign changes of the nonzero valve current at t >= ``after_s`` (chattering)."""
        return self.metrics_window(after_s).valve_reversals


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Per-run metrics of a batch; ``diverged_at_s`` is NaN for runs that did not diverge."""

    metrics: np.ndarray
    diverged_at_s: np.ndarray
    seeds: tuple

    @property
    def diverged(self) -> np.ndarray:
        return np.isfinite(self.diverged_at_s)

    def to_dataframe(self):
        """One row per run: metrics, diverged, diverged_at_s."""
        import pandas as pd

        df = pd.DataFrame(self.metrics, columns=list(kernel.METRIC_NAMES))
        df["diverged"] = self.diverged
        df["diverged_at_s"] = self.diverged_at_s
        return df

    def run_metrics(self, i: int) -> RunMetrics:
        return RunMetrics.from_array(self.metrics[i])
