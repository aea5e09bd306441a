"""The plant of an identified machine (the ``[identified]`` section of a machine file).

P(s) = K prod_zeros (s^2 + 2 zeta w s + w^2) / (s prod_poles (s^2 + 2 zeta w s + w^2)): the
structure of Eq. (20), cylinder velocity (m/s) -> header height (m), with the numbers that
``hhc identify`` measured instead of the paper's.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import control
import numpy as np

from hhc.params.identified import IdentifiedPlant

__all__ = ["identified_plant", "plant_from_vector"]


def _tf(
    hf_gain: float,
    poles: Sequence[tuple[float, float]],
    zeros: Sequence[tuple[float, float]],
    name: str,
) -> control.TransferFunction:
    num = np.array([float(hf_gain)])
    for f, z in zeros:
        w = 2 * np.pi * f
        num = np.polymul(num, [1.0, 2 * z * w, w * w])
    den = np.array([1.0, 0.0])
    for f, z in poles:
        w = 2 * np.pi * f
        den = np.polymul(den, [1.0, 2 * z * w, w * w])
    return control.tf(num, den, inputs="l_c_dot", outputs="h", name=name)


def identified_plant(section: IdentifiedPlant) -> control.TransferFunction:
    """The identified P(s) as a python-control transfer function (input l_c_dot, output h)."""
    return _tf(
        section.hf_gain,
        [(m.wn_hz, m.zeta) for m in section.poles],
        [(m.wn_hz, m.zeta) for m in section.zeros],
        "identified",
    )


def plant_from_vector(theta: Iterable[float]) -> control.TransferFunction:
    """P(s) from the vector of :data:`hhc.params.identified.PLANT_PARAMETER_NAMES`."""
    k, fp1, zp1, fp2, zp2, fz1, zz1, fz2, zz2 = (float(x) for x in theta)
    return _tf(k, [(fp1, zp1), (fp2, zp2)], [(fz1, zz1), (fz2, zz2)], "identified")
