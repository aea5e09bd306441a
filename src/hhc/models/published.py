"""Eq. (20): the published plant P_com(s), cylinder velocity dl_c/dt (m/s) -> header height h (m)."""

from __future__ import annotations

import control

from hhc import paper

__all__ = ["published_plant"]


def published_plant() -> control.TransferFunction:
    """P_com(s) of Eq. (20) as a python-control transfer function.

    3.5832 (s+1.48+-12.9i)(s+1.05+-11.7i) / [s (s+1.35+-12.9i)(s+0.61+-8.87i)];
    input ``l_c_dot`` (m/s), output ``h`` (m).
    """
    return control.zpk(
        list(paper.EQ20_ZEROS),
        list(paper.EQ20_POLES),
        paper.EQ20_GAIN,
        inputs="l_c_dot",
        outputs="h",
        name="P_com",
    )
