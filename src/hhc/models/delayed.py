"""Rational transfer functions with an exact transport delay, G(s) e^{-sT}.

python-control has no time delay (its open issue #628): a ``TransferFunction`` is
rational. hhc keeps the rational part as a python-control object, so a user can carry on
with it, and the delay as an exact number beside it. Frequency responses use the exact
factor e^{-j omega T}; a Pade approximation is offered, never imposed.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

__all__ = ["DelayedTF", "as_delayed"]


@dataclass(frozen=True)
class DelayedTF:
    """``rational(s) * exp(-s * delay_s)`` for a SISO python-control transfer function.

    Attributes
    ----------
    rational : control.TransferFunction
        The delay-free part G(s).
    delay_s : float
        The transport delay T in seconds (>= 0).
    """

    rational: control.TransferFunction
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.rational, control.TransferFunction):
            object.__setattr__(self, "rational", control.tf(self.rational))
        if self.rational.ninputs != 1 or self.rational.noutputs != 1:
            raise ValueError("DelayedTF is SISO")
        if not np.isfinite(self.delay_s) or self.delay_s < 0:
            raise ValueError(f"delay_s = {self.delay_s!r}: expected a finite number >= 0 s")

    # --- evaluation -------------------------------------------------------------------
    def __call__(self, s: complex | np.ndarray) -> np.ndarray:
        """Evaluate at complex ``s`` (scalar or array), delay included exactly."""
        s = np.asarray(s, dtype=complex)
        num = np.polyval(self._num, s)
        den = np.polyval(self._den, s)
        return num / den * np.exp(-s * self.delay_s)

    def freqresp(self, omega_rad_s: np.ndarray) -> np.ndarray:
        """Complex frequency response at ``omega_rad_s`` (rad/s)."""
        return self(1j * np.asarray(omega_rad_s, dtype=float))

    @property
    def _num(self) -> np.ndarray:
        return np.atleast_1d(np.asarray(self.rational.num[0][0], dtype=float))

    @property
    def _den(self) -> np.ndarray:
        return np.atleast_1d(np.asarray(self.rational.den[0][0], dtype=float))

    # --- structure --------------------------------------------------------------------
    @property
    def relative_degree(self) -> int:
        """Degree of the denominator minus degree of the numerator of G(s)."""
        return len(np.trim_zeros(self._den, "f")) - len(np.trim_zeros(self._num, "f"))

    def poles(self) -> np.ndarray:
        """Poles of G(s) (the delay adds none)."""
        return np.roots(np.trim_zeros(self._den, "f"))

    def zeros(self) -> np.ndarray:
        """Zeros of G(s) (the delay adds none)."""
        num = np.trim_zeros(self._num, "f")
        return np.roots(num) if len(num) > 1 else np.array([], dtype=complex)

    def high_frequency_gain(self) -> float:
        """lim s^r G(s) for s -> infinity, with r the relative degree."""
        num = np.trim_zeros(self._num, "f")
        den = np.trim_zeros(self._den, "f")
        return float(num[0] / den[0])

    def __mul__(self, other: object) -> DelayedTF:
        """Series connection: rational parts multiply, delays add."""
        if isinstance(other, DelayedTF):
            return DelayedTF(self.rational * other.rational, self.delay_s + other.delay_s)
        if isinstance(other, (control.TransferFunction, control.StateSpace)):
            return DelayedTF(self.rational * control.tf(other), self.delay_s)
        if isinstance(other, (int, float)):
            return DelayedTF(self.rational * float(other), self.delay_s)
        return NotImplemented

    __rmul__ = __mul__

    def with_delay(self, delay_s: float) -> DelayedTF:
        """The same rational part with another delay."""
        return DelayedTF(self.rational, delay_s)

    # --- approximations ---------------------------------------------------------------
    def pade(self, order: int = 8) -> control.TransferFunction:
        """Rational approximation with a Pade(``order``) delay (python-control's ``pade``)."""
        if self.delay_s == 0.0:
            return self.rational
        num, den = control.pade(self.delay_s, order)
        return self.rational * control.tf(num, den)

    def __repr__(self) -> str:
        return f"DelayedTF(delay_s={self.delay_s:g}, rational=\n{self.rational})"


def as_delayed(sys: object, delay_s: float = 0.0) -> DelayedTF:
    """Wrap a python-control system (or a number) as a :class:`DelayedTF`."""
    if isinstance(sys, DelayedTF):
        return sys.with_delay(sys.delay_s + delay_s) if delay_s else sys
    if isinstance(sys, (int, float)):
        return DelayedTF(control.tf([float(sys)], [1.0]), delay_s)
    return DelayedTF(control.tf(sys), delay_s)
