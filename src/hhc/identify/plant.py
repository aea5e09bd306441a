"""The mechanical plant from the closed-loop multisine test, in the structure of Eq. (20).

**Frequency response with the excitation as the instrument.** In closed loop the height
noise reaches the cylinder through the controller, so a naive spectral estimate
S_uy / S_uu is biased towards the controller's inverse. The multisine is periodic with a
known period, and the response to it is periodic too, while noise and its feedback are
not. For each period p the Fourier coefficients U_p(f_k) of the cylinder position and
Y_p(f_k) of the height are taken at the excited harmonics f_k; the estimate at f_k is

    G(f_k) = mean_p Y_p(f_k) / mean_p U_p(f_k),

which equals S_ry / S_ru, the cross spectra with the periodic excitation r (Welch
segments of one period: R_p is the same in every period and cancels), i.e. the indirect
(joint input-output) estimate with the known excitation as the instrument. Its variance
comes from the spread over the periods (Pintelon and Schoukens, System Identification,
2nd ed., Sec. 2.4). The height is read only at the sensor's own update instants (held
readings are dropped), and every coefficient is taken by direct summation at the actual
sample times.

**Parametric fit.** h / l_c = s P(s) = K (s^2 + 2 zeta_z1 w_z1 s + w_z1^2)(...) /
((s^2 + 2 zeta_p1 w_p1 s + w_p1^2)(...)) e^{-s tau}: two pole pairs, two zero pairs, the
high-frequency gain K of Eq. (20) and a small latency tau of the height reading (sensor
processing, logger) that is not part of the plant. The integrator of Eq. (20) is the
cylinder position itself. The start values come from a linear (Sanathanan-Koerner) fit of
the frequency response; :func:`scipy.optimize.least_squares` then minimises the
variance-weighted complex error. Intervals: 95 % normal intervals from (J^T J)^-1, scaled by
the reduced chi-square when it exceeds 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import optimize, signal

from hhc.errors import InputError
from hhc.identify.logs import TidyLog
from hhc.identify.valve import Z95
from hhc.params.identified import PLANT_PARAMETER_NAMES

__all__ = [
    "FrequencyResponse",
    "PlantFit",
    "frequency_response",
    "fit_plant",
    "cramer_rao",
    "BANDS_HZ",
]

#: Bands checked for excitation (Hz): below, around and above the modes of Eq. (20).
BANDS_HZ = ((0.05, 0.3), (0.3, 1.0), (1.0, 1.6), (1.6, 2.5), (2.5, 4.0))
_SNR_MIN = 4.0
#: Largest damping ratio of a pole or zero pair of the fit (lightly damped modes).
ZETA_MAX = 0.35


@dataclass(frozen=True)
class FrequencyResponse:
    """Measured s P(j 2 pi f) (m of height per m of stroke) at the excited harmonics."""

    frequency_hz: np.ndarray
    response: np.ndarray
    std: np.ndarray
    snr_u: np.ndarray
    snr_y: np.ndarray
    periods: int
    period_s: float
    warnings: tuple[str, ...]
    train_periods: tuple[int, int]
    holdout_periods: tuple[int, int]

    def to_dict(self) -> dict[str, Any]:
        return {
            "frequency_hz": self.frequency_hz.tolist(),
            "gain": np.abs(self.response).tolist(),
            "phase_deg": np.degrees(np.angle(self.response)).tolist(),
            "std": self.std.tolist(),
        }


def _coefficients(t: np.ndarray, x: np.ndarray, f_hz: np.ndarray, t0: float) -> np.ndarray:
    """Fourier coefficients (2/N) sum x e^{-j w (t - t0)} of samples covering one period."""
    n = x.size
    ph = np.exp(-2j * np.pi * np.outer(f_hz, t - t0))
    return 2.0 / n * (ph @ (x - x.mean()))


def _smooth(v: np.ndarray, half: int = 6) -> np.ndarray:
    """Running median over +-``half`` harmonics."""
    n = v.size
    return np.array([np.median(v[max(0, i - half) : i + half + 1]) for i in range(n)])


def frequency_response(
    log: TidyLog, period_s: float, f_max_hz: float = 8.0, holdout: float = 0.25
) -> FrequencyResponse:
    """The instrument-variable frequency response of the cylinder-to-height plant from a
    closed-loop multisine log (see the module). The first period is skipped (transient);
    the last ``holdout`` share of periods is held back for the time-domain check."""
    n_per = period_s / log.period_s
    np_ = int(round(n_per))
    if abs(n_per - np_) > 0.02 * max(1.0, np_ * 1e-3) and abs(n_per - np_) > 0.05:
        raise InputError(
            f"{log.source}: period {period_s} s is not a whole number of log samples "
            f"({log.period_s:.6g} s); expected --period to match the multisine"
        )
    total = (log.t_s.size - np_) // np_
    if total < 3:
        raise InputError(
            f"{log.source}: {log.t_s[-1] - log.t_s[0]:.1f} s holds {max(total, 0)} whole periods of "
            f"{period_s:g} s after the first; expected at least 3 (run `hhc test-signal multisine`)"
        )
    starts = [np_ * (1 + p) for p in range(total)]
    good = [s for s in starts if log.valid[s : s + np_].all()]
    warnings: list[str] = []
    if len(good) < len(starts):
        warnings.append(
            f"{len(starts) - len(good)} of {len(starts)} periods skipped: gaps in the log at "
            + ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in log.gaps)
        )
    if len(good) < 3:
        raise InputError(
            f"{log.source}: {len(good)} whole periods without gaps; expected at least 3"
        )
    n_hold = max(1, int(round(holdout * len(good))))
    train = good[:-n_hold]
    if len(train) < 2:
        raise InputError(f"{log.source}: {len(good)} good periods; expected at least 3")
    h_nyq = 0.5 / log.height_period_s
    k_max = int(min(f_max_hz, 0.8 * h_nyq) * period_s)
    f = np.arange(1, k_max + 1) / period_s
    hidx, ht, hy = log.height_samples()
    us, ys = [], []
    for s in train:
        t0 = log.t_s[s]
        sel = slice(s, s + np_)
        us.append(_coefficients(log.t_s[sel], log.cylinder_pos_m[sel], f, t0))
        hs = (hidx >= s) & (hidx < s + np_)
        ys.append(_coefficients(ht[hs], hy[hs], f, t0))
    u = np.array(us)
    y = np.array(ys)
    m = u.shape[0]
    um, ym = u.mean(axis=0), y.mean(axis=0)
    vu = np.var(u, axis=0, ddof=1) / m
    vy = np.var(y, axis=0, ddof=1) / m
    cyu = np.mean((y - ym) * np.conj(u - um), axis=0) * m / (m - 1) / m
    snr_u = np.abs(um) / np.sqrt(vu + 1e-300)
    snr_y = np.abs(ym) / np.sqrt(vy + 1e-300)
    # an excited tone stands out of the noise and well above the distortion that the
    # nonlinear machine puts on the harmonics nobody excited (periodic, so it averages in)
    level = np.abs(um)
    excited = (snr_u > 3 * _SNR_MIN) & (snr_y > _SNR_MIN)
    excited &= level > 0.1 * np.percentile(level[excited], 75) if excited.any() else excited
    g = ym / np.where(um == 0, 1, um)
    # the noise spectra are smooth (sensor noise, quantisation): a running median over the
    # neighbouring tones estimates them far better than each tone's own few periods, and
    # noisy weights would cost the fit efficiency
    # (the height noise reaches the stroke through the controller: their noise correlates)
    vy_s, vu_s = _smooth(vy), _smooth(vu)
    c_s = _smooth(cyu.real) + 1j * _smooth(cyu.imag)
    var_g = np.abs(g) ** 2 * (
        vy_s / np.abs(ym) ** 2 + vu_s / np.abs(um) ** 2 - 2 * np.real(c_s / (ym * np.conj(um)))
    )
    std = np.sqrt(np.maximum(var_g, 1e-30))
    for lo, hi in BANDS_HZ:
        inside = (f >= lo) & (f < hi)
        n_ok = int(np.count_nonzero(excited & inside))
        if n_ok < 2:
            warnings.append(
                f"no excitation between {lo:g} and {hi:g} Hz ({n_ok} usable tones): the identified "
                "plant cannot be trusted there"
            )
    if np.count_nonzero(excited) < 12:
        raise InputError(
            f"{log.source}: {int(np.count_nonzero(excited))} excited tones found with period "
            f"{period_s:g} s; expected at least 12 (is --period the multisine's period?)"
        )
    return FrequencyResponse(
        frequency_hz=f[excited],
        response=g[excited],
        std=std[excited],
        snr_u=snr_u[excited],
        snr_y=snr_y[excited],
        periods=len(train),
        period_s=period_s,
        warnings=tuple(warnings),
        train_periods=(train[0], train[-1] + np_),
        holdout_periods=(good[-n_hold], good[-1] + np_),
    )


# --- parametric fit ---------------------------------------------------------------------
#: The machine file's plant parameters (the order its covariance refers to), then the latency.
_PARAM_NAMES = (*PLANT_PARAMETER_NAMES, "latency_s")


def _quad(s: np.ndarray, f_hz: float, zeta: float) -> np.ndarray:
    w = 2 * np.pi * f_hz
    return s * s + 2 * zeta * w * s + w * w


def _model(theta: np.ndarray, f_hz: np.ndarray) -> np.ndarray:
    s = 2j * np.pi * f_hz
    k, fp1, zp1, fp2, zp2, fz1, zz1, fz2, zz2, tau = theta
    return (
        k
        * _quad(s, fz1, zz1)
        * _quad(s, fz2, zz2)
        / (_quad(s, fp1, zp1) * _quad(s, fp2, zp2))
        * np.exp(-s * tau)
    )


def _sk_start(frf: FrequencyResponse, tau: float) -> np.ndarray | None:
    """Start values from a Sanathanan-Koerner linear fit of degree 4 / 4."""
    f = frf.frequency_hz
    s = 2j * np.pi * f / (2 * np.pi * 2.0)  # scaled: s / (2 pi 2 Hz) keeps the matrix conditioned
    g = frf.response * np.exp(2j * np.pi * f * tau)
    wgt = 1.0 / frf.std
    den_prev = np.ones_like(s)
    coef = None
    for _ in range(8):
        # N(s) = sum b_i s^i (i = 0..4), D(s) = s^4 + sum a_i s^i (i = 0..3)
        cols = [s**i for i in range(5)] + [-g * s**i for i in range(4)]
        a = np.column_stack(cols) * (wgt / np.abs(den_prev))[:, None]
        b = g * s**4 * wgt / np.abs(den_prev)
        a_r = np.vstack([a.real, a.imag])
        b_r = np.concatenate([b.real, b.imag])
        coef = np.linalg.lstsq(a_r, b_r, rcond=None)[0]
        den_prev = s**4 + sum(coef[5 + i] * s**i for i in range(4))
    if coef is None:
        return None
    scale = 2 * np.pi * 2.0
    zeros = np.roots(coef[4::-1]) * scale
    poles = np.roots(np.concatenate([[1.0], coef[:4:-1][::-1][::-1]])) * scale
    poles = np.roots(np.concatenate([[1.0], coef[8:4:-1]])) * scale
    k = coef[4]

    def pairs(r: np.ndarray) -> list[tuple[float, float]] | None:
        up = [x for x in r if x.imag > 1e-6]
        if len(up) != 2:
            return None
        return sorted(((abs(x) / (2 * np.pi), -x.real / abs(x)) for x in up), reverse=True)

    pp, zz = pairs(poles), pairs(zeros)
    if pp is None or zz is None:
        return None
    return np.array(
        [k, pp[1][0], pp[1][1], pp[0][0], pp[0][1], zz[1][0], zz[1][1], zz[0][0], zz[0][1], tau]
    )


def _peak_start(frf: FrequencyResponse, tau: float) -> np.ndarray:
    """Fallback start values: poles at the gain's peaks, zeros at its dips."""
    f, mag = frf.frequency_hz, np.abs(frf.response)
    band = (f > 0.8) & (f < 3.5)
    fb, mb = f[band], mag[band]
    if fb.size < 3:
        return np.array([mag[-1], 1.4, 0.1, 2.0, 0.1, 1.8, 0.1, 2.1, 0.1, tau])
    p1 = fb[np.argmax(mb)]
    z1 = fb[np.argmin(mb)]
    return np.array(
        [
            mag[-1],
            min(p1, z1 * 0.9),
            0.1,
            max(p1, z1) * 1.05,
            0.1,
            z1,
            0.1,
            max(p1, z1) * 1.08,
            0.1,
            tau,
        ]
    )


@dataclass(frozen=True)
class PlantFit:
    """The identified s P(s): parameters :data:`_PARAM_NAMES`, their covariance, the data."""

    theta: np.ndarray
    cov: np.ndarray
    chi2_dof: float
    frf: FrequencyResponse
    holdout_nrmse: float = float("nan")
    t_s: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    measured_m: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    predicted_m: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    def value(self, name: str) -> float:
        return float(self.theta[_PARAM_NAMES.index(name)])

    def std(self, name: str) -> float:
        i = _PARAM_NAMES.index(name)
        return float(math.sqrt(max(self.cov[i, i], 0.0)))

    def interval(self, name: str) -> list[float]:
        x, h = self.value(name), Z95 * self.std(name)
        return [x - h, x + h]

    def modes(self, kind: str) -> list[dict[str, Any]]:
        """Poles or zeros, fastest first, each with its 95 % intervals."""
        out = []
        for i in (1, 2):
            out.append(
                {
                    "wn_hz": self.value(f"{kind}{i}_hz"),
                    "zeta": self.value(f"{kind}{i}_zeta"),
                    "wn_hz_interval": self.interval(f"{kind}{i}_hz"),
                    "zeta_interval": self.interval(f"{kind}{i}_zeta"),
                }
            )
        return sorted(out, key=lambda m: m["wn_hz"], reverse=True)

    def response(self, f_hz: np.ndarray) -> np.ndarray:
        return _model(self.theta, np.asarray(f_hz, dtype=float))


def _sort_pairs(theta: np.ndarray) -> np.ndarray:
    th = theta.copy()
    for a, b in ((1, 3), (5, 7)):
        if th[a] > th[b]:
            th[[a, a + 1, b, b + 1]] = th[[b, b + 1, a, a + 1]]
    return th


def fit_plant(frf: FrequencyResponse) -> PlantFit:
    """Least-squares fit of the Eq. (20) structure (see the module) to ``frf``."""
    f = frf.frequency_hz
    # Eq. (20)'s structure: two LIGHTLY damped pole pairs and zero pairs (|zeta| <= 0.35);
    # a broad pair would only model noise or the few low-frequency tones
    lo = [-np.inf, 0.05, 0.001, 0.05, 0.001, 0.05, -ZETA_MAX, 0.05, -ZETA_MAX, 0.0]
    hi = [np.inf, 20.0, ZETA_MAX, 20.0, ZETA_MAX, 20.0, ZETA_MAX, 20.0, ZETA_MAX, 0.2]

    def res(th: np.ndarray) -> np.ndarray:
        return _residuals(th, frf)

    starts = []
    for tau in (0.0, 0.01, 0.025, 0.05):
        st = _sk_start(frf, tau)
        if st is not None:
            starts.append(st)
        starts.append(_peak_start(frf, tau))
    best = None
    for st in starts:
        st = np.clip(_sort_pairs(st), np.array(lo) + 1e-9, np.array(hi) - 1e-9)
        try:
            sol = optimize.least_squares(
                res, st, bounds=(lo, hi), method="trf", x_scale="jac", max_nfev=3000
            )
        except ValueError:
            continue
        if best is None or sol.cost < best.cost:
            best = sol
    if best is None:
        raise InputError(
            "the plant fit found no solution; expected a multisine log with excitation"
        )
    theta = _sort_pairs(best.x)
    sol = optimize.least_squares(res, theta, bounds=(lo, hi), method="trf", x_scale="jac")
    theta = sol.x
    dof = max(2 * f.size - theta.size, 1)
    chi2 = float(2 * sol.cost / dof)
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * max(chi2, 1.0)
    except np.linalg.LinAlgError:
        cov = np.full((theta.size, theta.size), np.inf)
    return PlantFit(theta=theta, cov=cov, chi2_dof=chi2, frf=frf)


def _residuals(theta: np.ndarray, frf: FrequencyResponse) -> np.ndarray:
    """The fit's weighted complex error (real and imaginary parts), each of unit variance:
    ``frf.std`` is the std of the complex estimate (E|e|^2 = std^2), so its real and
    imaginary parts each have std / sqrt(2). (Weighting by std alone halved the chi-square
    and doubled the covariance when it was below 1.)"""
    r = (_model(theta, frf.frequency_hz) - frf.response) * (math.sqrt(2.0) / frf.std)
    return np.concatenate([r.real, r.imag])


def cramer_rao(frf: FrequencyResponse, theta: np.ndarray) -> np.ndarray:
    """The Cramer-Rao bound on the covariance of the parameters :data:`_PARAM_NAMES` at
    ``theta`` (e.g. a known machine's truth) for the noise level of ``frf``: (J^T J)^-1 with
    J the Jacobian of the weighted residuals (central differences). No unbiased estimate
    from this frequency response can do better; a fit error many times its square root is a
    bias, one within it the information limit of the test."""
    th = np.asarray(theta, dtype=float)
    step = 1e-6 * np.maximum(np.abs(th), 1e-3)
    cols = []
    for i, h in enumerate(step):
        e = np.zeros_like(th)
        e[i] = h
        cols.append((_residuals(th + e, frf) - _residuals(th - e, frf)) / (2 * h))
    jac = np.column_stack(cols)
    return np.asarray(np.linalg.inv(jac.T @ jac))


def holdout_check(fit: PlantFit, log: TidyLog) -> PlantFit:
    """Predict the height from the logged cylinder position with the fitted s P(s) e^{-s tau}
    over the whole log; NRMSE on the fresh height readings of the held-back periods (the
    sensor offset taken from the training periods)."""
    th = fit.theta
    t = log.t_s
    k = th[0]
    num = np.array([k])
    den = np.array([1.0])
    for i, j in ((5, 6), (7, 8)):
        w = 2 * np.pi * th[i]
        num = np.polymul(num, [1.0, 2 * th[j] * w, w * w])
    for i, j in ((1, 2), (3, 4)):
        w = 2 * np.pi * th[i]
        den = np.polymul(den, [1.0, 2 * th[j] * w, w * w])
    x = log.cylinder_pos_m - log.cylinder_pos_m[0]
    sys = signal.dlti(*signal.cont2discrete((num, den), log.period_s, method="bilinear")[:2])
    y = signal.dlsim(sys, x)[1].ravel()
    pred = np.interp(t - th[9], t, y)
    hidx, ht, hy = log.height_samples()
    a, b = fit.frf.train_periods
    c, d = fit.frf.holdout_periods
    tr = (hidx >= a) & (hidx < b) & log.valid[hidx]
    ho = (hidx >= c) & (hidx < d) & log.valid[hidx]
    offset = float(np.mean(hy[tr] - pred[hidx[tr]]))
    meas, p = hy[ho], pred[hidx[ho]] + offset
    nrmse = float(np.sqrt(np.mean((meas - p) ** 2) / np.mean((meas - meas.mean()) ** 2)))
    return PlantFit(
        theta=fit.theta,
        cov=fit.cov,
        chi2_dof=fit.chi2_dof,
        frf=fit.frf,
        holdout_nrmse=nrmse,
        t_s=ht[ho],
        measured_m=meas,
        predicted_m=p,
    )
