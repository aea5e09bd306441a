"""Calibration of the open geometry to Eq. (20) and the Table II comparison."""

from __future__ import annotations

import pytest

from hhc import paper
from hhc.analysis.calibration import (
    FREE_PARAMETERS,
    calibrate,
    calibration_report,
    table_ii_comparison,
)
from hhc.params.io import replace
from hhc.params.machine import MachineParams

PARAMS = MachineParams()


def test_defaults_are_the_calibration():
    """The machine defaults are what calibrate() computes (stored to 1e-6)."""
    result = calibrate(PARAMS)
    assert result.success
    for key, value in result.values.items():
        assert getattr(PARAMS, key) == pytest.approx(value, abs=2e-6), key
    assert set(result.values) == set(FREE_PARAMETERS)
    # reproducible: the same call gives the same numbers
    assert calibrate(PARAMS).values == result.values


def test_default_residuals_within_tolerance():
    """Eq. (20): frequencies within 5 %, damping within 0.02, high-frequency gain within 10 %."""
    rows = calibration_report(PARAMS)
    fitted = [r for r in rows if r.tolerance != float("inf")]
    assert len(fitted) == 9
    assert all(r.ok for r in fitted), [r.to_dict() for r in fitted if not r.ok]
    gain = next(r for r in rows if r.name == "high-frequency gain")
    assert gain.eq20 == paper.EQ20_GAIN


def test_table_axle_distance_fails():
    """With Table I's a = 2.0 m (re-fitted) the pitch pole is far below Eq. (20)'s 1.415 Hz."""
    result = calibrate(PARAMS, fixed={"a_m": 2.0})
    pole1 = next(r for r in result.residuals if r.name == "pole 1 frequency (Hz)")
    assert pole1.error < -0.15
    assert not result.success


def test_calibration_depends_on_the_height():
    """A different operating point needs different geometry: the fit is not a constant."""
    other = calibrate(PARAMS, height_m=0.6).values
    assert other["gamma_0_rad"] != pytest.approx(PARAMS.gamma_0_rad, abs=1e-3)


def test_table_ii_comparison():
    rows = table_ii_comparison(PARAMS)
    assert [r["symbol"] for r in rows] == list(paper.TABLE_II)
    for row in rows:
        assert row["table_ii"] == paper.TABLE_II[row["symbol"]]
        if row["model"] is not None:
            assert row["difference"] == pytest.approx(row["model"] - row["table_ii"])
    by = {r["symbol"]: r for r in rows}
    # Table II is inconsistent (tests/reference/README.md): its F_Az is an order of magnitude off the model
    assert abs(by["F_Az_N"]["difference"]) > 1e5
    assert by["F_f_N"]["model"] + by["F_r_N"]["model"] == pytest.approx(
        PARAMS.total_mass_kg * PARAMS.g_m_s2
    )


def test_machine_validation_rejects_open_stroke():
    from hhc.errors import InputError

    with pytest.raises(InputError):
        replace(PARAMS, l_c_max_m=3.0)
    with pytest.raises(InputError):
        replace(PARAMS, l_c_min_m=2.2)
