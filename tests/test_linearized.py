"""Eqs. (17)-(19) as a state space, with the output linearization of Eqs. (6) and (9)."""

import control
import numpy as np
import pytest

from hhc.analysis.limits import plant_tf
from hhc.analysis.modes import transmission_modes
from hhc.models import linearized_plant
from hhc.models.linearized import output_map
from hhc.params import MachineParams
from tests.reference import paper_values as ref


def test_mechanical_eigenvalues_match_the_recorded_reading():
    a = linearized_plant().A
    eig = np.linalg.eigvals(a)
    # tests/reference/README.md: -1.349+-12.388i, -0.608+-8.984i and zeros (l_c integrator, rigid mode); 1e-3 abs
    for target in ref.EQ17_19_EIGS:
        assert np.min(np.abs(eig - target)) < 1e-3
    assert np.sum(np.abs(eig) < 1e-6) == 3


def test_output_map_from_geometry():
    out = output_map(MachineParams())
    # tests/reference/README.md: dh = dv + 2.755 dtheta - 3.558 dbeta (three digits)
    assert out.dtheta_gain_m_rad == pytest.approx(ref.OUTPUT_DTHETA, abs=5e-4)
    assert out.dbeta_gain_m_rad == pytest.approx(ref.OUTPUT_DBETA, abs=5e-4)


def test_minimal_order_is_five():
    g = plant_tf("linearized")
    assert len(g.poles()) == 5  # Section IV-A: velocity input gives order 5
    assert np.sum(np.abs(g.poles()) < 1e-6) == 1


def test_linearized_matches_eq20_within_5_percent():
    # issue acceptance: natural frequencies of the linearized plant within 5 % of Eq. (20)
    poles, zeros = transmission_modes(plant_tf("linearized"))
    eq20_poles, eq20_zeros = transmission_modes(plant_tf("published"))
    for a, b in zip(poles + zeros, eq20_poles + eq20_zeros, strict=False):
        assert a.wn_hz == pytest.approx(b.wn_hz, rel=0.05)


def test_input_derivative_removed_exactly():
    # the shifted states remove l_c'': h' at t=0+ of a unit velocity step is the
    # instantaneous gain C B = 1*(-0.1624) + 2.755*(-0.44167) - 3.558*(-1.0995) ~ 2.53
    sys = linearized_plant()
    cb = float((sys.C @ sys.B)[0, 0])
    expected = -0.1624 + ref.OUTPUT_DTHETA * -0.44167 + ref.OUTPUT_DBETA * -1.0995
    assert cb == pytest.approx(expected, rel=2e-3)
    g = control.tf(sys)
    assert g(1e6j) * 1e6j == pytest.approx(cb, rel=1e-3)
