"""Static equilibrium of the nonlinear model (hhc.analysis.equilibrium)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hhc.analysis.equilibrium import equilibrium, equilibrium_at_length, height_range_m
from hhc.errors import InputError
from hhc.models.kinematics import linkage
from hhc.params.machine import MachineParams

PARAMS = MachineParams()
WEIGHT = PARAMS.total_mass_kg * PARAMS.g_m_s2


def _header_moment_residual(eq, params):
    """Eq. (10) with beta'' = 0: gravity moment of the header about A against the cylinder's."""
    link = linkage(eq.l_c_m, eq.theta_rad, eq.v_m, params)
    grav = params.m_h_kg * params.g_m_s2 * (link.x_cgh_m - link.x_A_m)
    cyl = eq.F_l_N * params.l_f_m * math.sin(link.rho_rad)
    return grav - cyl


@settings(max_examples=30, deadline=None)
@given(l_c=st.floats(PARAMS.l_c_min_m, PARAMS.l_c_max_m))
def test_equilibrium_residual_and_force_balance(l_c):
    """Residual below 1e-6 of the weight; tire forces carry the weight; Eq. (10) holds."""
    eq = equilibrium_at_length(l_c, PARAMS)
    assert eq.residual_N < 1e-6 * WEIGHT
    assert eq.F_f_N + eq.F_r_N == pytest.approx(WEIGHT, rel=1e-9)
    assert abs(_header_moment_residual(eq, PARAMS)) < 1e-6 * WEIGHT
    # Eq. (14) with the header at rest: F_Az = F_l sin(phi) + m_h g
    assert eq.F_Az_N == pytest.approx(
        eq.F_l_N * math.sin(eq.phi_rad) + PARAMS.m_h_kg * PARAMS.g_m_s2, rel=1e-9
    )
    assert eq.F_Ax_N == pytest.approx(eq.F_l_N * math.cos(eq.phi_rad), rel=1e-9)


@settings(max_examples=30, deadline=None)
@given(
    l1=st.floats(PARAMS.l_c_min_m, PARAMS.l_c_max_m),
    l2=st.floats(PARAMS.l_c_min_m, PARAMS.l_c_max_m),
)
def test_equilibrium_height_monotonic(l1, l2):
    if abs(l1 - l2) < 1e-9:
        return
    lo, hi = sorted((l1, l2))
    assert equilibrium_at_length(hi, PARAMS).h_m > equilibrium_at_length(lo, PARAMS).h_m


def test_default_operating_point():
    eq = equilibrium()
    assert eq.h_m == pytest.approx(PARAMS.h_set_m, abs=1e-9)
    assert eq.residual_N < 1e-6 * WEIGHT
    assert eq.x[3:] == (0.0, 0.0)
    again = equilibrium_at_length(eq.l_c_m, PARAMS)
    assert again.theta_rad == pytest.approx(eq.theta_rad, abs=1e-12)


def test_height_range_covers_study_range():
    lo, hi = height_range_m(PARAMS)
    assert lo < 0.1 and hi > 1.0


@pytest.mark.parametrize("height", [-5.0, 3.0])
def test_unreachable_set_point(height):
    lo, hi = height_range_m(PARAMS)
    with pytest.raises(InputError) as info:
        equilibrium(height, PARAMS)
    msg = str(info.value)
    assert "\n" not in msg
    assert f"{lo:.4g} m to {hi:.4g} m" in msg


def test_length_outside_stroke():
    with pytest.raises(InputError, match="stroke"):
        equilibrium_at_length(PARAMS.l_c_max_m + 0.01, PARAMS)
