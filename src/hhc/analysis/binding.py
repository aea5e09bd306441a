"""Which of the paper's two limits binds for a machine (Sections IV-B and IV-C).

The paper names two limits on the bandwidth of header height feedback: the lightly damped,
non-collocated zeros of the under-actuated mechanics (Sec. IV-B) and the transport delay
of the hydraulics (Sec. IV-C). :func:`binding_limit` removes each in turn and asks how
much a PI tuned for the widest band under Ms <= 2 (:func:`hhc.analysis.tuning.tune_pid`,
the delay exact) gains:

- the machine as it is;
- without the delay;
- with the delay, the plant's complex zero pairs moved to better damping ratios at their
  own natural frequencies (poles and high-frequency gain kept);
- without the delay and with the damped zeros.

The limit whose removal buys more bandwidth binds. Bandwidth is |S| = 0 dB, the paper's
definition (``bandwidth_hz`` in hhc); the tuning maximises that same bandwidth.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field

import control
import numpy as np

from hhc.analysis.tuning import tune_pid
from hhc.models.delayed import DelayedTF
from hhc.models.published import with_zero_damping

__all__ = ["BindingLimit", "binding_limit", "zeros_damped", "WHAT_IF_ZERO_DAMPINGS"]

#: The damping ratios the zeros are moved to (Eq. 20's are 0.114 and 0.089).
WHAT_IF_ZERO_DAMPINGS = (0.2, 0.4, 0.7)


def zeros_damped(plant: control.TransferFunction, zeta: float) -> control.TransferFunction:
    """``plant`` with every complex zero pair at damping ratio ``zeta`` (same natural
    frequencies); poles and the high-frequency gain are kept."""
    tf = control.tf(plant)
    num, den = np.asarray(tf.num[0][0], float), np.asarray(tf.den[0][0], float)
    gain = float(num[np.flatnonzero(num)[0]] / den[0])
    return control.zpk(with_zero_damping(tf.zeros(), zeta), tf.poles(), gain)


@dataclass(frozen=True)
class BindingLimit:
    """Tuned-PI bandwidths (Hz, |S| = 0 dB) with each limit removed, and which one binds."""

    delay_s: float
    bandwidth_hz: float
    no_delay_hz: float
    damped_zeros_hz: dict[float, float]
    no_delay_damped_zeros_hz: dict[float, float]
    #: the peak-sensitivity bound the PI was tuned under (tune_pid's)
    ms_max: float = field(default_factory=lambda: _TUNE_MS_MAX)

    @property
    def delay_gain(self) -> float:
        return self.no_delay_hz / self.bandwidth_hz

    @property
    def best_zero_damping(self) -> float:
        return max(self.damped_zeros_hz, key=self.damped_zeros_hz.__getitem__)

    @property
    def zeros_gain(self) -> float:
        return self.damped_zeros_hz[self.best_zero_damping] / self.bandwidth_hz

    @property
    def binding(self) -> str:
        """``"delay"`` or ``"zeros"``: the limit whose removal buys more bandwidth."""
        return "delay" if self.delay_gain >= self.zeros_gain else "zeros"

    def statement(self) -> str:
        """A few sentences for the report, every number from the fields."""
        z = self.best_zero_damping
        nd_best = max(self.no_delay_damped_zeros_hz, key=self.no_delay_damped_zeros_hz.__getitem__)
        head = (
            "the transport delay"
            if self.binding == "delay"
            else "the lightly damped, non-collocated zeros of the mechanics"
        )
        text = (
            f"The binding limit for this machine is {head}. A PI tuned for the widest band under "
            f"Ms <= {self.ms_max:g} reaches {self.bandwidth_hz:.3f} Hz (|S| = 0 dB) with the {self.delay_s:g} s delay. "
            f"Without the delay it would reach {self.no_delay_hz:.3f} Hz ({self.delay_gain:.2f}x); "
            f"with the delay kept, damping the zeros (best: damping ratio {z:g}) gives at most "
            f"{self.damped_zeros_hz[z]:.3f} Hz ({self.zeros_gain:.2f}x)."
        )
        if self.binding == "delay":
            text += (
                f" Once the delay is gone the zeros take over: damping them to {nd_best:g} raises "
                f"{self.no_delay_hz:.3f} Hz to {self.no_delay_damped_zeros_hz[nd_best]:.3f} Hz."
            )
        return text

    def to_dict(self) -> dict:
        return {
            "delay_s": self.delay_s,
            "binding": self.binding,
            "bandwidth_hz": self.bandwidth_hz,
            "no_delay_hz": self.no_delay_hz,
            "damped_zeros_hz": {f"{k:g}": v for k, v in self.damped_zeros_hz.items()},
            "no_delay_damped_zeros_hz": {
                f"{k:g}": v for k, v in self.no_delay_damped_zeros_hz.items()
            },
            "statement": self.statement(),
        }


#: The bound of :func:`hhc.analysis.tuning.tune_pid` the binding analysis tunes under.
_TUNE_MS_MAX: float = inspect.signature(tune_pid).parameters["ms_max"].default


def _tuned_bandwidth_hz(plant: control.TransferFunction, delay_s: float) -> float:
    act = DelayedTF(control.tf([1.0], [1.0]), delay_s)
    try:
        return float(tune_pid(plant, act, "PI", objective="S=0dB").bandwidth_hz)
    except RuntimeError:  # no PI meets the constraints on this what-if: no band at all
        return 0.0


def binding_limit(
    plant: control.TransferFunction,
    delay_s: float,
    zero_dampings: tuple[float, ...] = WHAT_IF_ZERO_DAMPINGS,
) -> BindingLimit:
    """Tune a PI on ``plant`` (cylinder velocity -> height) as it is, without the delay,
    with damped zeros and with both (see the module docstring)."""
    if delay_s <= 0:
        raise ValueError(
            f"delay_s = {delay_s!r}: expected a delay > 0 s (there is nothing to remove)"
        )
    damped = {z: zeros_damped(plant, z) for z in zero_dampings}
    return BindingLimit(
        delay_s=float(delay_s),
        bandwidth_hz=_tuned_bandwidth_hz(plant, delay_s),
        no_delay_hz=_tuned_bandwidth_hz(plant, 0.0),
        damped_zeros_hz={z: _tuned_bandwidth_hz(p, delay_s) for z, p in damped.items()},
        no_delay_damped_zeros_hz={z: _tuned_bandwidth_hz(p, 0.0) for z, p in damped.items()},
    )
