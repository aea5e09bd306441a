"""Look-ahead (preview) feedforward: the remedy the paper's conclusion names first.

Feedback alone cannot beat the limits of Section IV. With preview of the ground ahead,
the header can be moved *before* the ground under it changes: the command is issued a
delay T early and shaped by a stable approximate inverse of the plant. The feedback loop
stays as it is (two degrees of freedom): with a perfect preview the height error is zero
and the feedback has nothing to do.

Two preview sources:

- :class:`TerrainSensor`: a forward-looking range sensor ``lead_m`` ahead of the cutter
  bar, sampled at ``sample_rate_hz`` with Gaussian noise and crop-stubble outliers (a
  share of readings land on stubble, up to ``outlier_height_m`` above the ground), cleaned
  by a running median centred on each reading (known half a window later). The
  machine's own pitch and heave are taken as compensated (an IMU on the sensor mount).
- :class:`TerrainMap`: a stored elevation map (e.g. from a previous pass or a survey)
  with a grid ``resolution_m``, per-cell noise and a bias, read at the position a GNSS
  receiver reports: with a Gauss-Markov position error and an uncompensated ``latency_s``
  (the machine thinks it is v * latency behind where it is).

The ground the tires will meet passed under the header 1-3 s earlier, where the machine's
own height sensor measured it: :class:`SelfMeasuredGround` (height sensor plus an
accelerometer on the header) estimates it with much less noise than the forward sensor,
for the prediction of the body's motion (:func:`body_motion_prediction`).

:func:`preview_targets` turns either into the absolute height target the header must
reach T seconds ahead; :func:`feedforward_command` shapes it into a cylinder velocity
command with an approximate inverse of the plant. :func:`hedged_target` makes the target
robust to an error in the assumed delay.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import control
import numpy as np
from scipy import signal
from scipy.ndimage import median_filter

from hhc.controllers.forward_sensor import ForwardSensor
from hhc.controllers.vibration import HeaderVibration, rejection_sos
from hhc.errors import check_number
from hhc.terrain.profiles import Terrain

__all__ = [
    "TerrainSensor",
    "TerrainMap",
    "SelfMeasuredGround",
    "complementary_filters",
    "preview_targets",
    "preview_fallback",
    "PreviewSource",
    "body_motion_prediction",
    "feedforward_command",
    "feedforward_lead_s",
    "hedged_target",
    "InverseKind",
]

InverseKind = Literal["kinematic", "full"]


@dataclass(frozen=True)
class TerrainSensor:
    """Forward-looking terrain sensor on the header.

    Attributes
    ----------
    lead_m : distance of the measured spot ahead of the cutter bar, m.
    sample_rate_hz : reading rate, Hz.
    noise_std_m : standard deviation of the range noise, m.
    outlier_rate : share of readings that hit crop stubble (0-1).
    outlier_height_m : stubble readings are uniformly up to this far above ground, m.
    median_window : samples of the causal running median that rejects outliers (odd, >= 1).
    seed : seed of the noise and outliers.
    """

    lead_m: float = 3.0
    sample_rate_hz: float = 50.0
    noise_std_m: float = 0.01
    outlier_rate: float = 0.05
    outlier_height_m: float = 0.15
    median_window: int = 7
    seed: int = 0

    def __post_init__(self) -> None:
        check_number("lead_m", self.lead_m, low=0.0)
        check_number("sample_rate_hz", self.sample_rate_hz, low=0.0, strict=True)
        check_number("noise_std_m", self.noise_std_m, low=0.0)
        check_number("outlier_height_m", self.outlier_height_m, low=0.0)
        if not 0.0 <= self.outlier_rate <= 1.0:
            raise ValueError(
                f"outlier_rate = {self.outlier_rate!r}: expected a share between 0 and 1"
            )
        if self.median_window < 1 or self.median_window % 2 == 0:
            raise ValueError(
                f"median_window = {self.median_window!r}: expected an odd whole number >= 1"
            )

    def readings(self, terrain: Terrain, t_s: np.ndarray, x_header_m: np.ndarray):
        """(sample times s, measured positions m, cleaned elevations m) over the run."""
        period = 1.0 / self.sample_rate_hz
        t_read = np.arange(t_s[0], t_s[-1] + 0.5 * period, period)
        x_read = np.interp(t_read, t_s, x_header_m) + self.lead_m
        rng = np.random.default_rng(self.seed)
        z = np.asarray(terrain.elevation_m(x_read), dtype=float)
        z = z + self.noise_std_m * rng.standard_normal(z.size)
        hits = rng.random(z.size) < self.outlier_rate
        z = z + hits * rng.uniform(0.0, self.outlier_height_m, z.size)
        if self.median_window > 1:
            # centred running median, registered at the spot it is centred on: the cleaned
            # value of reading k is known once reading k + half has arrived (see
            # :attr:`cleaning_lag`), which the preview allows for. (A running median over
            # the current and previous readings, registered at the newest spot, would
            # place the ground half a window = 0.15 m at 50 Hz and 2.5 m/s behind.)
            z = median_filter(z, size=self.median_window, mode="nearest")
        return t_read, x_read, z

    @property
    def cleaning_lag(self) -> int:
        """Readings that must follow reading k before its cleaned value is known."""
        return self.median_window // 2


@dataclass(frozen=True)
class TerrainMap:
    """A stored elevation map read through GNSS.

    Attributes
    ----------
    resolution_m : grid cell length along the path, m (cells store the mean elevation).
    noise_std_m : per-cell elevation noise, m.
    bias_m : elevation bias of the whole map, m.
    gnss_error_std_m : standard deviation of the along-track position error, m.
    gnss_correlation_s : correlation time of that error (first-order Gauss-Markov), s.
    latency_s : uncompensated position latency, s.
    seed : seed of the map noise and the GNSS error.
    """

    resolution_m: float = 1.0
    noise_std_m: float = 0.01
    bias_m: float = 0.0
    gnss_error_std_m: float = 0.05
    gnss_correlation_s: float = 10.0
    latency_s: float = 0.05
    seed: int = 0

    def __post_init__(self) -> None:
        check_number("resolution_m", self.resolution_m, low=0.0, strict=True)
        check_number("noise_std_m", self.noise_std_m, low=0.0)
        if not math.isfinite(self.bias_m):
            raise ValueError(f"bias_m = {self.bias_m!r}: expected a finite number")
        check_number("gnss_error_std_m", self.gnss_error_std_m, low=0.0)
        check_number("gnss_correlation_s", self.gnss_correlation_s, low=0.0, strict=True)
        check_number("latency_s", self.latency_s, low=0.0)

    def grid(self, terrain: Terrain, x_min_m: float, x_max_m: float, rng: np.random.Generator):
        """(cell centres m, stored elevations m) covering [x_min, x_max]."""
        r = self.resolution_m
        edges = np.arange(math.floor(x_min_m / r) * r - r, x_max_m + 2 * r, r)
        fine = np.linspace(0.0, 1.0, 9)[None, :]
        samples = edges[:-1, None] + r * fine
        cells = (
            np.asarray(terrain.elevation_m(samples.ravel()), dtype=float)
            .reshape(samples.shape)
            .mean(axis=1)
        )
        cells = cells + self.bias_m + self.noise_std_m * rng.standard_normal(cells.size)
        return edges[:-1] + 0.5 * r, cells

    def position_error_m(
        self, t_s: np.ndarray, speed_m_s: float, rng: np.random.Generator
    ) -> np.ndarray:
        """GNSS along-track error plus the latency lag at each time, m."""
        dt = float(t_s[1] - t_s[0]) if t_s.size > 1 else 1.0  # a uniform time grid
        a = math.exp(-dt / self.gnss_correlation_s)
        w = rng.standard_normal(t_s.size)
        w[0] /= math.sqrt(1.0 - a * a)  # start in the stationary distribution
        e = signal.lfilter([self.gnss_error_std_m * math.sqrt(1.0 - a * a)], [1.0, -a], w)
        return e - speed_m_s * self.latency_s


def complementary_filters(
    crossover_hz: float, dt_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete (bilinear) second-order sections of the complementary pair with tau = 1 / (2 pi fc):

    - L(s) = (3 tau s + 1) / (tau s + 1)^3, the low-pass of the preview's ground (it falls
      off as 3 / (tau s)^2, so little of the forward sensor's noise gets past fc);
    - H(s) = 1 - L(s) = tau^2 s^2 (tau s + 3) / (tau s + 1)^3, the high-pass of the self-measured
      ground (second order at low frequency, so the inertial height's drift is cut);
    - G(s) = H(s) / s^2 = tau^2 (tau s + 3) / (tau s + 1)^3, the height error the high-passed
      double integral of the accelerometer leaves per unit of acceleration noise.

    L + H = 1: the true ground passes unchanged whatever the phase of the filters; only the
    errors are split (the forward sensor's below fc, the self-measured ground's above).
    """
    check_number("crossover_hz", crossover_hz, low=0.0, strict=True)
    tau = 1.0 / (2.0 * math.pi * crossover_hz)
    den = np.poly1d([tau, 1.0]) ** 3
    nums = (
        np.poly1d([3.0 * tau, 1.0]),
        np.poly1d([tau**3, 3.0 * tau**2, 0.0, 0.0]),
        np.poly1d([tau**3, 3.0 * tau**2]),
    )
    out = []
    for num in nums:
        z, p, k = signal.tf2zpk(num.coeffs, den.coeffs)
        out.append(signal.zpk2sos(*signal.bilinear_zpk(z, p, k, 1.0 / dt_s)))
    return out[0], out[1], out[2]


#: How long the header vibration runs before a run starts, s (ten time constants of the
#: self-measured ground's 0.1 Hz high-pass, so its start-up transient has died out).
VIBRATION_PREROLL_S = 20.0


def _sosfilt_from(sos: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Causal filter started at rest at the first sample's level (no start-up step)."""
    return signal.sosfilt(sos, x, zi=signal.sosfilt_zi(sos) * x[0])[0]


@dataclass(frozen=True)
class SelfMeasuredGround:
    """The ground under the header, measured by the machine itself as it drives over it.

    ground = header absolute height - measured height above ground. The height is the
    controller's own height sensor (``height_noise_std_m`` white, one reading every
    ``period_s``; its noise is drawn here from ``seed``, a stream independent of the
    feedback's draw of the same sensor's noise). The header's absolute height comes from an
    accelerometer on the header, integrated twice: its white noise (``accel_noise_m_s2_rt_hz``,
    m/s^2 per sqrt(Hz), one-sided) and drift make the absolute height good only above a few
    tenths of a hertz, so the estimate is high-passed and the preview's ground (the forward
    sensor or the map, read at the same spot) supplies the part below ``crossover_hz``
    (:func:`complementary_filters`). A constant accelerometer bias leaves a constant ground
    offset in the filters' steady state, which the prediction (deviations only) does not see;
    a bias that drifts within a run is not modelled.

    Only readings taken by time t are used at time t (the spot must have passed under the
    header); a spot not reached yet (the tires' ground at high speed with a long horizon)
    falls back to the preview's reading.
    """

    height_noise_std_m: float = 0.005
    period_s: float = 0.01
    accel_noise_m_s2_rt_hz: float = 1e-3
    crossover_hz: float = 0.1
    seed: int = 0
    #: Vibration at the accelerometer (:class:`~hhc.controllers.vibration.HeaderVibration`),
    #: None: none.
    vibration: HeaderVibration | None = None
    #: Knife frequency the accelerometer signal is notched at before the integration, Hz
    #: (:func:`~hhc.controllers.vibration.rejection_sos`); None: no notch.
    notch_hz: float | None = None

    def __post_init__(self) -> None:
        if self.notch_hz is not None:
            check_number("notch_hz", self.notch_hz, low=0.0, strict=True)
        check_number("height_noise_std_m", self.height_noise_std_m, low=0.0)
        check_number("period_s", self.period_s, low=0.0, strict=True)
        check_number("accel_noise_m_s2_rt_hz", self.accel_noise_m_s2_rt_hz, low=0.0)
        check_number("crossover_hz", self.crossover_hz, low=0.0, strict=True)

    def readings(self, terrain: Terrain, t_s: np.ndarray, x_header_m: np.ndarray):
        """(reading times s, positions m, measured ground m, inertial-height error m).

        The measured ground is the true ground minus the height sensor's noise; the
        inertial-height error is the accelerometer's white noise through G(s) (the
        high-passed double integral), added after the high-pass in :meth:`estimate`."""
        t_k = np.arange(t_s[0], t_s[-1] + 0.5 * self.period_s, self.period_s)
        x_k = np.interp(t_k, t_s, x_header_m)
        rng = np.random.default_rng(self.seed)
        z = np.asarray(
            terrain.elevation_m(x_k), dtype=float
        ) - self.height_noise_std_m * rng.standard_normal(t_k.size)
        # white noise of one-sided density n: samples of std n sqrt(fs / 2)
        accel = (
            self.accel_noise_m_s2_rt_hz
            * math.sqrt(0.5 / self.period_s)
            * rng.standard_normal(t_k.size)
        )
        _, _, g = complementary_filters(self.crossover_hz, self.period_s)
        notch = None if self.notch_hz is None else rejection_sos(self.notch_hz, self.period_s)
        if notch is not None:
            # the notch acts on the whole signal; the header's true motion at the knife
            # frequency (its response to the ground there is well under a millimetre) is
            # neglected, so only the error is filtered here
            accel = signal.sosfilt(notch, accel)
        error = signal.sosfilt(g, accel)
        if self.vibration is not None:
            # the knife and the thresher run long before the run starts: the filters see
            # the vibration from VIBRATION_PREROLL_S earlier, so that no start-up transient
            # of the double integration (a sine switched on at t = 0 has a velocity offset)
            # enters the run
            pre = int(round(VIBRATION_PREROLL_S / self.period_s))
            t_pre = t_k[0] + (np.arange(-pre, t_k.size)) * self.period_s
            vib = self.vibration.acceleration_m_s2(t_pre)
            if notch is not None:
                vib = signal.sosfilt(notch, vib)
            error = error + signal.sosfilt(g, vib)[pre:]
        return t_k, x_k, z, error

    def estimate(
        self,
        terrain: Terrain,
        t_s: np.ndarray,
        x_header_m: np.ndarray,
        query_m: np.ndarray,
        preview_m: np.ndarray,
    ) -> np.ndarray:
        """Ground at ``query_m[i]`` (a spot behind the header) as known at ``t_s[i]``: the
        high-passed self-measured ground plus the low-passed ``preview_m`` (the preview
        source's estimate of the same spots)."""
        t_s, query_m = np.asarray(t_s, dtype=float), np.asarray(query_m, dtype=float)
        preview_m = np.asarray(preview_m, dtype=float)
        t_k, x_k, z_k, e_k = self.readings(terrain, t_s, np.asarray(x_header_m, dtype=float))
        newest = np.clip(np.searchsorted(t_k, t_s + 1e-12, side="right") - 1, 0, t_k.size - 1)
        late = query_m > x_k[newest]  # not measured yet: the preview's reading alone
        measured = np.where(late, preview_m, np.interp(query_m, x_k, z_k))
        error = np.where(late, 0.0, np.interp(query_m, x_k, e_k))
        dt = float(t_s[1] - t_s[0])  # a uniform time grid
        low, high, _ = complementary_filters(self.crossover_hz, dt)
        return _sosfilt_from(high, measured) + error + _sosfilt_from(low, preview_m)


PreviewSource = TerrainSensor | TerrainMap | ForwardSensor


def _forward_sensor_at(
    source: ForwardSensor,
    terrain: Terrain,
    t_s: np.ndarray,
    x_header_m: np.ndarray,
    query: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(ground m, confidence) of a :class:`ForwardSensor` at ``query[i]`` as known at
    ``t_s[i]``: a spot whose window is not complete yet holds the newest known spot."""
    est = source.estimate(terrain, t_s, x_header_m)
    z, _, fallback = est.at(np.asarray(query, dtype=float), t_s, source.blend_m)
    return z, fallback


def preview_fallback(
    source: PreviewSource,
    terrain: Terrain,
    t_s: np.ndarray,
    x_header_m: np.ndarray,
    speed_m_s: float,
    horizon_s: float,
) -> np.ndarray:
    """True where the preview's ground ``horizon_s`` ahead is in fallback (held, so the
    feedforward rests on the feedback): for a :class:`ForwardSensor` (see
    :meth:`~hhc.controllers.forward_sensor.GroundEstimate.at`); never for the others."""
    t_s = np.asarray(t_s, dtype=float)
    if not isinstance(source, ForwardSensor):
        return np.zeros(t_s.size, dtype=bool)
    x_header_m = np.asarray(x_header_m, dtype=float)
    query = x_header_m + speed_m_s * horizon_s
    return _forward_sensor_at(source, terrain, t_s, x_header_m, query)[1]


def preview_targets(
    source: PreviewSource,
    terrain: Terrain,
    t_s: np.ndarray,
    x_header_m: np.ndarray,
    speed_m_s: float,
    horizon_s: float,
    offset_m: float = 0.0,
) -> np.ndarray:
    """Estimated ground elevation ``horizon_s`` ahead of each time, under the header tip
    (``offset_m`` = 0) or a point ``offset_m`` ahead of it (negative: the tires behind).

    Only what the source has delivered by time t is used: a sensor whose spot is nearer
    than ``speed * horizon_s`` can only hold its newest reading (the preview falls short).
    """
    t_s = np.asarray(t_s, dtype=float)
    x_header_m = np.asarray(x_header_m, dtype=float)
    query = x_header_m + speed_m_s * horizon_s + offset_m
    if isinstance(source, ForwardSensor):
        return _forward_sensor_at(source, terrain, t_s, x_header_m, query)[0]
    if isinstance(source, TerrainSensor):
        t_read, x_read, z_read = source.readings(terrain, t_s, x_header_m)
        est = np.interp(query, x_read, z_read)
        # the newest cleaned reading available at each time
        newest = np.searchsorted(t_read, t_s + 1e-12, side="right") - 1 - source.cleaning_lag
        newest = np.clip(newest, 0, t_read.size - 1)
        late = query > x_read[newest]
        est[late] = z_read[newest[late]]
        return est
    rng = np.random.default_rng(source.seed)
    centres, cells = source.grid(terrain, float(query.min()) - 5.0, float(query.max()) + 5.0, rng)
    believed = query + source.position_error_m(t_s, speed_m_s, rng)
    return np.interp(believed, centres, cells)


def body_motion_prediction(
    tire_model: control.StateSpace,
    z_front_m: np.ndarray,
    z_rear_m: np.ndarray,
    dt_s: float,
) -> np.ndarray:
    """Header height change (m) the tires will cause, from the previewed ground under them.

    ``tire_model`` maps (z_f, z_f_dot, z_r, z_r_dot) to the header height, cylinder held:
    the linearization of the nonlinear model (Eqs. 1-16) with the tire ground inputs. The
    ground under the tires passed under the header (and the preview) seconds earlier, so
    the prediction uses measured ground only. Rates are differences of the samples.
    """
    zf, zr = np.asarray(z_front_m, dtype=float), np.asarray(z_rear_m, dtype=float)
    u = np.vstack([zf - zf[0], np.gradient(zf, dt_s), zr - zr[0], np.gradient(zr, dt_s)])
    sysd = control.c2d(control.ss(tire_model), dt_s, method="zoh")
    t = np.arange(zf.size) * dt_s
    return np.asarray(control.forced_response(sysd, t, u).outputs).reshape(-1)


def hedged_target(
    target_at: Callable[[float], np.ndarray], horizon_s: float, hedge_s: float
) -> np.ndarray:
    """The preview target for a delay known only within +-``hedge_s``: the mean of the
    targets for the shortest and the longest delay, (r(t + H - D) + r(t + H + D)) / 2.

    ``target_at(h)`` is the target series previewed ``h`` seconds ahead, ``horizon_s`` = H
    the nominal horizon, ``hedge_s`` = D <= H. Against the target of the true delay, which
    is the nominal one shifted by d (|d| <= D), the hedged target responds with the real
    gain cos(omega D) instead of 1: that is the gain k that minimizes the worst residual
    |1 - k e^{j omega d}| over |d| <= D (sin(omega D) instead of 2 sin(omega D / 2)) for
    omega D < pi / 2. A timing error then cannot turn the cancellation of a mode into
    excitation as early; the price is cos(omega D) of the cancellation when the delay is
    exact. Above 1 / (4 D) the cosine turns negative (the inverse's filter damps it): at
    high ground speed, where the terrain moves to those frequencies, the hedge costs
    accuracy on the nominal machine.
    """
    check_number("hedge_s", hedge_s, low=0.0)
    if hedge_s > horizon_s:
        raise ValueError(f"hedge_s = {hedge_s!r}: expected at most the horizon {horizon_s!r}")
    if hedge_s == 0.0:
        return np.asarray(target_at(horizon_s), dtype=float)
    return 0.5 * (
        np.asarray(target_at(horizon_s - hedge_s), dtype=float)
        + np.asarray(target_at(horizon_s + hedge_s), dtype=float)
    )


def feedforward_lead_s(inverse: InverseKind, filter_s: float) -> float:
    """Low-frequency lag of the inverse's filter, s: request targets this much further
    ahead (besides the delay T) so that the filter's lag is previewed away."""
    return {"kinematic": 1.0, "full": 2.0}[inverse] * filter_s


def feedforward_command(
    target_abs_m: np.ndarray,
    dt_s: float,
    plant: control.TransferFunction,
    inverse: InverseKind,
    filter_s: float,
) -> np.ndarray:
    """Cylinder velocity command (m/s) that makes the plant's height follow ``target_abs_m``.

    ``inverse`` and ``filter_s`` have no defaults here: a design's come from
    :data:`hhc.controllers.registry.FEEDFORWARD_DEFAULTS` (through :class:`~hhc.controllers.design.Design`).

    ``target_abs_m[k]`` is the absolute height wanted T + :func:`feedforward_lead_s`
    seconds after sample k (the delay and the filter lag are compensated by that shift).
    The approximate inverse is:

    - ``"kinematic"``: s / (G (tau s + 1)) with G = lim s P(s) at s -> 0, the linkage's
      kinematic gain; it ignores the lightly damped modes and is robust to them;
    - ``"full"``: P(s)^-1 / (tau s + 1)^2 (P is minimum phase, so the inverse is stable; its
      poles are the plant's lightly damped zeros, so model errors ring).
    """
    check_number("filter_s", filter_s, low=0.0, strict=True)
    num = np.trim_zeros(np.asarray(plant.num[0][0], dtype=float), "f")
    den = np.trim_zeros(np.asarray(plant.den[0][0], dtype=float), "f")
    lag = np.array([filter_s, 1.0])
    if inverse == "kinematic":
        if abs(den[-1]) > 1e-12 * abs(den).max():
            raise ValueError(
                "the kinematic inverse needs a plant with an integrator (velocity input)"
            )
        gain = num[-1] / den[-2]
        f_num, f_den = np.array([1.0, 0.0]) / gain, lag
    elif inverse == "full":
        f_num, f_den = den, np.polymul(num, np.polymul(lag, lag))
    else:
        raise ValueError(f"inverse = {inverse!r}: expected 'kinematic' or 'full'")
    # bilinear map of the poles and zeros, run as second-order sections: a polynomial
    # (b, a) of this order has its poles crowd z = 1 as dt_s falls and loses them to
    # round-off (2 % off at 1 ms and unstable below 0.3 ms on the paper combine)
    z, p, k = signal.tf2zpk(f_num, f_den)
    sos = signal.zpk2sos(*signal.bilinear_zpk(z, p, k, 1.0 / dt_s))
    target = np.asarray(target_abs_m, dtype=float)
    # start from rest at the first target so the filter sees no initial step
    zi = signal.sosfilt_zi(sos) * target[0]
    return signal.sosfilt(sos, target, zi=zi)[0]
