"""Eq. (20): the published plant P_com(s), cylinder velocity dl_c/dt (m/s) -> header height h (m)."""

from __future__ import annotations

import math

import control
import numpy as np

from hhc import paper
from hhc.errors import InputError

__all__ = ["published_plant", "with_zero_damping"]


def with_zero_damping(zeros, zeta: float) -> list[complex]:
    """``zeros`` with every complex pair moved to damping ratio ``zeta`` at its own natural
    frequency (real zeros are kept): the what-if of better damped non-collocated zeros."""
    if not (math.isfinite(zeta) and 0.0 < zeta < 1.0):
        raise InputError(f"zero_damping = {zeta!r}: expected a damping ratio in (0, 1)")
    out: list[complex] = []
    for z in np.asarray(zeros, dtype=complex):
        if abs(z.imag) < 1e-12:
            out.append(complex(z.real))
            continue
        wn = abs(z)
        out.append(complex(-zeta * wn, math.copysign(wn * math.sqrt(1.0 - zeta * zeta), z.imag)))
    return out


def published_plant(zero_damping: float | None = None) -> control.TransferFunction:
    """P_com(s) of Eq. (20) as a python-control transfer function.

    3.5832 (s+1.48+-12.9i)(s+1.05+-11.7i) / [s (s+1.35+-12.9i)(s+0.61+-8.87i)];
    input ``l_c_dot`` (m/s), output ``h`` (m).

    ``zero_damping`` (a what-if, not the paper's plant): both zero pairs moved to this
    damping ratio at their natural frequencies (2.07 and 1.87 Hz); the high-frequency gain
    3.5832 is kept. Eq. (20)'s zeros have damping 0.114 and 0.089.

    Examples
    --------
    >>> import hhc
    >>> P = hhc.published_plant()
    >>> P.ninputs, P.noutputs, round(float(P.num[0][0][0]), 4)
    (1, 1, 3.5832)
    """
    zeros = (
        list(paper.EQ20_ZEROS)
        if zero_damping is None
        else with_zero_damping(paper.EQ20_ZEROS, zero_damping)
    )
    return control.zpk(
        zeros,
        list(paper.EQ20_POLES),
        paper.EQ20_GAIN,
        inputs="l_c_dot",
        outputs="h",
        name="P_com"
        if zero_damping is None
        else "P_com_zeta" + format(zero_damping, "g").replace(".", "p"),
    )
