"""Eqs. (1)-(9): the linkage geometry of hhc.models.kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hhc.errors import InputError
from hhc.models.kinematics import (
    gamma_of_l_c,
    l_c_of_gamma,
    l_c_of_relative_angle,
    linkage,
    triangle_limits_m,
)
from hhc.params.machine import MachineParams

PARAMS = MachineParams()
LENGTHS = st.floats(PARAMS.l_c_min_m, PARAMS.l_c_max_m)
PITCH = st.floats(-0.1, 0.1)
HEAVE = st.floats(-0.2, 0.1)


@settings(max_examples=40, deadline=None)
@given(l_c=LENGTHS, theta=PITCH, v=HEAVE)
def test_linkage_closes(l_c, theta, v):
    """The cylinder triangle built from point positions closes to 1e-9 m (Eqs. 1-2)."""
    link = linkage(l_c, theta, v, PARAMS)
    assert link.closure_m < 1e-9
    # Eq. (1) round trip and Eq. (4)-style bookkeeping: gamma = gamma_0 - beta - theta
    assert l_c_of_gamma(link.gamma_rad, PARAMS.l_ins_m, PARAMS.l_f_m) == pytest.approx(
        l_c, abs=1e-12
    )
    assert link.gamma_rad == pytest.approx(PARAMS.gamma_0_rad - link.beta_rad - theta, abs=1e-12)
    # Eq. (5)-(6): A rotates rigidly with the body
    assert math.hypot(link.x_A_m, link.z_A_m - v) == pytest.approx(PARAMS.l_t1_m, abs=1e-12)
    # Eqs. (7)-(8): the header CG is l_cgh from A
    assert math.hypot(link.x_cgh_m - link.x_A_m, link.z_cgh_m - link.z_A_m) == pytest.approx(
        PARAMS.l_cgh_m, abs=1e-12
    )


@settings(max_examples=40, deadline=None)
@given(l1=LENGTHS, l2=LENGTHS, theta=PITCH, v=HEAVE)
def test_tip_height_monotonic_in_l_c(l1, l2, theta, v):
    """Extending the cylinder lifts the header tip (body held still)."""
    if abs(l1 - l2) < 1e-9:
        return
    lo, hi = sorted((l1, l2))
    assert linkage(hi, theta, v, PARAMS).z_tip_m > linkage(lo, theta, v, PARAMS).z_tip_m


def test_gamma_derivatives_match_finite_differences():
    for l_c in np.linspace(PARAMS.l_c_min_m, PARAMS.l_c_max_m, 5):
        g, g1, g2 = gamma_of_l_c(l_c, PARAMS.l_ins_m, PARAMS.l_f_m)
        h = 1e-5
        gp, g1p, _ = gamma_of_l_c(l_c + h, PARAMS.l_ins_m, PARAMS.l_f_m)
        gm, g1m, _ = gamma_of_l_c(l_c - h, PARAMS.l_ins_m, PARAMS.l_f_m)
        assert g1 == pytest.approx((gp - gm) / (2 * h), rel=1e-8)
        assert g2 == pytest.approx((g1p - g1m) / (2 * h), rel=1e-6)


def test_relative_angle_round_trip():
    link = linkage(1.9, 0.01, -0.05, PARAMS)
    assert l_c_of_relative_angle(link.beta_rad + 0.01, PARAMS) == pytest.approx(1.9, abs=1e-12)
    with pytest.raises(InputError):
        l_c_of_relative_angle(PARAMS.gamma_0_rad + 0.1, PARAMS)


def test_open_triangle_rejected():
    lo, hi = triangle_limits_m(PARAMS)
    with pytest.raises(InputError, match="closing triangle"):
        linkage(hi + 0.01, 0.0, 0.0, PARAMS)
    with pytest.raises(InputError):
        linkage(lo, 0.0, 0.0, PARAMS)


def test_pivot_height_h0():
    """Table I: A is h0 = 1.2 m above ground with unloaded tires and theta = 0."""
    link = linkage(1.9, 0.0, 0.0, PARAMS)
    assert PARAMS.body_cg_height_m + link.z_A_m == pytest.approx(PARAMS.h0_m, abs=1e-12)
