"""The plant factory: it follows the machine, says which plant it made, warns about machine
keys the plant ignores, and the simulator packs the same plants."""

import json
import warnings

import numpy as np
import pytest

from hhc.models.plants import PlantWarning, make_plant
from hhc.models.published import published_plant
from hhc.params import MachineParams
from hhc.sim.plant import NonlinearPlant, for_simulation, published
from tests.cli import run

LIGHT = {"m_h_kg": 4500.0, "I_h_kg_m2": 20000.0}


def test_auto_follows_the_machine():
    assert make_plant().kind == "published"  # the paper combine: Eq. (20) as printed
    assert make_plant("auto", MachineParams(delay_s=0.1, valve_bandwidth_hz=20.0)).kind == (
        "published"  # the actuator keys act outside the plant
    )
    light = make_plant("auto", MachineParams(**LIGHT))
    assert light.kind == "nonlinear" and light.ignored_keys == ()
    # the light header moves the linearized plant's poles
    assert not np.allclose(
        np.sort_complex(light.tf.poles()), np.sort_complex(make_plant("nonlinear").tf.poles())
    )


def test_a_plant_that_ignores_machine_keys_says_so():
    with pytest.warns(PlantWarning, match="m_h_kg, I_h_kg_m2"):
        p = make_plant("published", MachineParams(**LIGHT))
    assert p.ignored_keys == ("m_h_kg", "I_h_kg_m2")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the paper combine: nothing to warn about
        make_plant("published")


def test_the_factory_returns_python_control_objects_the_simulator_packs():
    p = make_plant("published")
    assert p.tf is p.tf  # built once
    w = 1j * np.array([0.5, 7.0, 13.0])
    np.testing.assert_allclose(p.tf(w), published_plant()(w))
    sim = for_simulation(p)
    np.testing.assert_array_equal(sim.a, published().a)  # the well-scaled cascade
    assert isinstance(for_simulation(make_plant("nonlinear", height_m=0.3)), NonlinearPlant)


def test_limits_names_the_plant_and_warns_on_stderr(capsys, tmp_path):
    machine = tmp_path / "light.toml"
    machine.write_text("m_h_kg = 4500.0\nI_h_kg_m2 = 20000.0\n", encoding="utf-8")
    base = ["limits", "--json", "--machine", str(machine), "--out", str(tmp_path / "f")]
    code, out, err = run(capsys, *base, "--plant", "published")
    data = json.loads(out)
    assert code == 0 and data["plant"] == "published"
    assert data["ignored_machine_keys"] == ["m_h_kg", "I_h_kg_m2"]
    assert err.startswith("hhc: warning: plant 'published'") and "m_h_kg" in err
    code, out, err = run(capsys, *base)  # auto: the machine's own mechanics
    data = json.loads(out)
    assert code == 0 and data["plant"] == "nonlinear" and not err
    assert "nonlinear" in data["plant_label"]
