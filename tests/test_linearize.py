"""Linearization of the nonlinear model against Eq. (20) (hhc.analysis.linearize)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hhc import paper
from hhc.analysis.linearize import jacobians, linearize, minimal_order, nonlinear_plant
from hhc.models import multibody as mb
from hhc.params.machine import MachineParams

PARAMS = MachineParams()


@pytest.fixture(scope="module")
def lin():
    return linearize(None, PARAMS)


def _upper(roots):
    return sorted((complex(r) for r in roots if complex(r).imag > 1e-9), key=abs)


def test_matches_eq20(lin):
    """Eq. (20): the four non-trivial poles and the four zeros.

    Tolerances: natural frequencies within 5 %, damping ratios within 0.02 (absolute),
    high-frequency gain within 10 % of 3.5832.
    """
    for model, target in ((lin.poles, paper.EQ20_POLES), (lin.zeros, paper.EQ20_ZEROS)):
        m, t = _upper(model), _upper(target)
        assert len(m) == len(t) == 2
        for a, b in zip(m, t, strict=False):
            assert abs(a) == pytest.approx(abs(b), rel=0.05)
            assert -a.real / abs(a) == pytest.approx(-b.real / abs(b), abs=0.02)
    # one integrator (velocity input)
    assert min(abs(p) for p in lin.poles) < 1e-6
    assert lin.hf_gain == pytest.approx(paper.EQ20_GAIN, rel=0.10)
    assert lin.relative_degree == 1
    # the same from the Markov parameter C B directly
    p = lin.plant
    assert float((p.C @ p.B)[0, 0]) == pytest.approx(lin.hf_gain, rel=1e-6)


def test_orders(lin):
    """Section IV-A: velocity input gives order 5, force input (pressure valve) order 6."""
    assert lin.order == 5
    force = linearize(None, PARAMS, actuator="force")
    assert force.order == 6
    assert force.relative_degree == 2
    # tests/reference/README.md: the force-input zeros equal the velocity-input zeros
    assert np.allclose(_upper(force.zeros), _upper(lin.zeros), rtol=1e-5)
    # and the force-input model's locked-cylinder modes are not its poles any more
    assert len(force.poles) == 6


def test_minimal_order_detects_cancellation():
    sys = control.ss(control.tf([1, 2], [1, 3, 2]))  # (s+2)/((s+1)(s+2))
    assert minimal_order(sys) == 1


def test_named_signals(lin):
    assert lin.ss.state_labels == list(mb.VELOCITY_STATES)
    assert lin.ss.input_labels == list(mb.VELOCITY_INPUTS)
    assert lin.ss.output_labels == list(mb.OUTPUTS)
    plant = nonlinear_plant()
    assert plant.input_labels == ["l_c_dot"] and plant.output_labels == ["h"]
    assert plant.nstates == 5


def test_fd_error_small(lin):
    assert lin.fd_error < 1e-6


def test_jacobians_exact_on_polynomial():
    fun = lambda z: np.array([z[0] ** 3 + z[1], np.sin(z[1]) * z[0]])
    z0 = np.array([0.7, -0.3])
    jac, err = jacobians(fun, z0, np.array([1e-3, 1e-3]))
    exact = np.array([[3 * 0.7**2, 1.0], [np.sin(-0.3), 0.7 * np.cos(-0.3)]])
    assert np.allclose(jac, exact, rtol=1e-10, atol=1e-12)
    assert err < 1e-6


def test_small_amplitude_simulation_matches_linearization(lin):
    """A 1 mm smooth cylinder stroke: nonlinear vs linearized height within 2 % of the peak.

    The cylinder velocity is a raised-cosine pulse of 0.4 s moving the cylinder 1 mm; both
    models are integrated with solve_ivp for 4 s.
    """
    eq = lin.operating_point
    stroke, width = 1e-3, 0.4
    packed = mb.pack_params(PARAMS)

    def u_of_t(t):
        return stroke / width * (1 - np.cos(2 * np.pi * t / width)) if t < width else 0.0

    def nl(t, x):
        u = np.zeros(7)
        u[0] = u_of_t(t)
        return mb.velocity_rhs_kernel(x, u, packed)

    a, b = lin.plant.A, lin.plant.B[:, 0]

    def li(t, dx):
        return a @ dx + b * u_of_t(t)

    t_eval = np.linspace(0, 4, 801)
    kw = dict(method="DOP853", rtol=1e-10, atol=1e-12, t_eval=t_eval, max_step=0.01)
    s_nl = solve_ivp(nl, (0, 4), eq.state, **kw)
    s_li = solve_ivp(li, (0, 4), np.zeros(5), **kw)
    h0 = eq.h_m
    h_nl = np.array([mb.velocity_output_kernel(x, np.zeros(7), packed)[0] for x in s_nl.y.T]) - h0
    h_li = (lin.plant.C @ s_li.y)[0]
    peak = np.max(np.abs(h_li))
    assert peak > 3e-3  # the height moves several mm per mm of cylinder (Eq. 20's gain)
    assert np.max(np.abs(h_nl - h_li)) < 0.02 * peak


def test_other_heights_linearize():
    for h in (0.1, 1.0):
        lin = linearize(h, PARAMS)
        assert lin.operating_point.h_m == pytest.approx(h, abs=1e-9)
        assert lin.order == 5


def test_operating_point_study():
    from hhc.analysis.operating_points import operating_point_study

    study = operating_point_study([0.1, PARAMS.h_set_m, 1.0], PARAMS)
    rows = study.to_rows()
    assert [r["height_m"] for r in rows] == [0.1, PARAMS.h_set_m, 1.0]
    ref = linearize(PARAMS.h_set_m, PARAMS)
    assert rows[1]["hf_gain"] == pytest.approx(ref.hf_gain, rel=1e-12)
    assert rows[1]["lf_gain"] == pytest.approx(ref.lf_gain, rel=1e-12)
    # extending the cylinder moves gamma away from the minimum of dgamma/dl_c: more gain
    assert rows[0]["hf_gain"] < rows[1]["hf_gain"] < rows[2]["hf_gain"]
    assert {"pole1_hz", "pole2_damping", "zero2_hz"} <= set(rows[0])
    assert study.l_c_m[0] < study.l_c_m[2]


def test_low_frequency_gain_near_eq20(lin):
    """Not fitted: s P(s) at s = 0 against Eq. (20)'s 6.27; within 5 % (tests/reference/README.md: +8 %)."""
    assert lin.lf_gain == pytest.approx(6.2687, rel=0.05)
