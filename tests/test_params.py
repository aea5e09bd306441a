"""Machine parameters: Table I defaults, frozen, and bad input refused in one line."""

import math

import pydantic
import pytest

from hhc.errors import InputError
from hhc.params import MachineParams, load_machine, machine_from_mapping, replace


def test_defaults_are_table_i():
    p = MachineParams()
    # Table I, exact values as printed
    assert (p.m_com_kg, p.m_h_kg, p.I_com_kg_m2, p.I_h_kg_m2) == (15000, 5000, 66000, 22000)
    assert (p.k_f_N_m, p.k_r_N_m, p.b_f_N_s_m, p.b_r_N_s_m) == (1303720, 1673600, 22400, 26300)
    assert (p.l_t1_m, p.l_h_m, p.l_ins_m, p.l_f_m, p.l_cgh_m) == (2.9, 4.6, 0.8, 1.7, 2.0)
    assert p.k_hydr_m_s_A == 0.032
    assert p.delay_s == 0.3  # Section III-A
    assert p.valve_bandwidth_hz == 10.0  # Section II-B
    assert math.isclose(p.valve_omega_rad_s, 2 * math.pi * 10.0)


def test_frozen():
    p = MachineParams()
    with pytest.raises(pydantic.ValidationError):
        p.m_h_kg = 1.0


def test_every_numeric_field_documents_unit_and_source():
    rows = MachineParams.describe()
    assert len(rows) >= 25
    for row in rows:
        assert row["unit"] and row["source"] and row["description"], row["key"]


@pytest.mark.parametrize(
    "data, key",
    [
        ({"m_h_kg": 0.0}, "m_h_kg"),
        ({"m_com_kg": -1.0}, "m_com_kg"),
        ({"I_h_kg_m2": -5.0}, "I_h_kg_m2"),
        ({"k_f_N_m": -1.0}, "k_f_N_m"),
        ({"b_r_N_s_m": -0.1}, "b_r_N_s_m"),
        ({"delay_s": -0.01}, "delay_s"),
        ({"valve_bandwidth_hz": 0.0}, "valve_bandwidth_hz"),
        ({"m_h_kg": float("nan")}, "m_h_kg"),
        ({"delay_s": float("inf")}, "delay_s"),
        ({"m_h_kg": "heavy"}, "m_h_kg"),
        ({"not_a_field": 1.0}, "not_a_field"),
    ],
)
def test_bad_values_are_one_line_errors(data, key):
    with pytest.raises(InputError) as info:
        machine_from_mapping(data, source="test")
    msg = str(info.value)
    assert "\n" not in msg
    assert key in msg
    value = next(iter(data.values()))
    assert str(value) in msg or repr(value) in msg


def test_error_states_expected_range_and_unit():
    with pytest.raises(InputError, match=r"'m_h_kg' = -5.0: expected a finite number > 0 kg"):
        machine_from_mapping({"m_h_kg": -5.0})
    with pytest.raises(InputError, match=r"valve_bandwidth_hz.*> 0 Hz"):
        machine_from_mapping({"valve_bandwidth_hz": -1.0})


def test_toml_file_overrides_and_nan(tmp_path):
    good = tmp_path / "m.toml"
    good.write_text('name = "lighter header"\nm_h_kg = 4000.0\ndelay_s = 0.15\n')
    p = load_machine(good)
    assert (p.m_h_kg, p.delay_s, p.name) == (4000.0, 0.15, "lighter header")
    assert p.m_com_kg == 15000.0
    bad = tmp_path / "nan.toml"
    bad.write_text("k_f_N_m = nan\n")
    with pytest.raises(InputError, match="k_f_N_m"):
        load_machine(bad)
    with pytest.raises(InputError, match="not valid TOML"):
        (tmp_path / "broken.toml").write_text("m_h_kg = = 3")
        load_machine(tmp_path / "broken.toml")
    with pytest.raises(InputError, match="cannot be read"):
        load_machine(tmp_path / "missing.toml")


def test_replace_validates():
    p = replace(MachineParams(), delay_s=0.1)
    assert p.delay_s == 0.1
    with pytest.raises(InputError):
        replace(p, delay_s=-1.0)
