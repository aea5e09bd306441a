"""Eq. (20): the published plant's poles and zeros against Section IV-B."""

import numpy as np
import pytest

from hhc.analysis.modes import transmission_modes
from hhc.errors import InputError
from hhc.models import published_plant
from tests.reference import paper_values as ref


def test_eq20_structure():
    p = published_plant()
    poles = p.poles()
    assert np.sum(np.abs(poles) < 1e-9) == 1  # one integrator: the velocity input
    assert len(poles) == 5 and len(p.zeros()) == 4  # order 5, Section IV-A


def test_eq20_modes_match_text():
    poles, zeros = transmission_modes(published_plant())
    # Eq. (20) / Section IV-B: natural frequency within 1 %, damping within 0.005
    for mode, wn, zeta in zip(poles, ref.EQ20_POLES_HZ, ref.EQ20_POLE_ZETA, strict=False):
        assert mode.wn_hz == pytest.approx(wn, rel=0.01)
        assert mode.zeta == pytest.approx(zeta, abs=0.005)
    for mode, wn, zeta in zip(zeros, ref.EQ20_ZEROS_HZ, ref.EQ20_ZERO_ZETA, strict=False):
        assert mode.wn_hz == pytest.approx(wn, rel=0.01)
        assert mode.zeta == pytest.approx(zeta, abs=0.005)


def test_eq20_minimum_phase_lightly_damped_zeros():
    # tests/reference/README.md: zeros in the left half plane, lightly damped (zeta < 0.12)
    zeros = published_plant().zeros()
    assert np.all(zeros.real < 0)
    _, z = transmission_modes(published_plant())
    assert all(m.zeta < 0.12 for m in z)


def test_zero_damping_what_if_moves_both_zero_pairs_only():
    """What-if of Sec. IV-B: both zero pairs of Eq. (20) at a new damping ratio, natural
    frequencies (2.07 and 1.87 Hz), poles and high-frequency gain kept (tolerance 1e-9)."""
    base, moved = published_plant(), published_plant(0.4)
    z0 = sorted(np.abs(base.zeros()))
    z1 = sorted(np.abs(moved.zeros()))
    assert np.allclose(z0, z1, rtol=1e-9)
    zetas = -moved.zeros().real / np.abs(moved.zeros())
    assert np.allclose(zetas, 0.4, atol=1e-9)
    assert np.allclose(
        sorted(base.poles(), key=lambda p: (p.real, p.imag)),
        sorted(moved.poles(), key=lambda p: (p.real, p.imag)),
        atol=1e-9,
    )
    assert abs(moved.num[0][0][0] / moved.den[0][0][0] - 3.5832) < 1e-9
    for bad in (0.0, 1.0, float("nan")):
        with pytest.raises(InputError, match="zero_damping"):
            published_plant(bad)
