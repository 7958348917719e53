"""Input files from Python: the libraries' readers, their messages as the command line's."""

import numpy as np
import pytest

import shakedown
from conftest import cli_error


def test_scene_reads_with_overrides_as_set_does(examples):
    scene = shakedown.read_scene(examples / "quick_biaxial.toml",
                                 {"loading.cycles": 2, "loading.amplitude": 0.25,
                                  "contact.normal_law": "linear", "output.energy_ledger": False})
    assert scene.cycles == 2 and scene.amplitude == 0.25 and scene.grain_count == 100
    assert 'normal_law = "linear"' in scene.to_toml()
    assert "energy_ledger = false" in scene.to_toml()
    # The resolved scene reads back to itself, overrides included.
    again = shakedown.parse_scene(scene.to_toml(), "again")
    def body(text):
        return [line for line in text.splitlines() if not line.startswith("# source")]
    assert body(again.to_toml()) == body(scene.to_toml())
    assert scene.with_overrides({"loading.cycles": 7}).cycles == 7


def test_bad_override_raises_the_command_lines_message(examples, program):
    scene = examples / "quick_biaxial.toml"
    with pytest.raises(shakedown.Error) as raised:
        shakedown.read_scene(scene, {"loading.cycles": -1})
    message = str(raised.value)
    assert "loading.cycles" in message and "out of range" in message
    assert message in cli_error(program, "dem", "check", scene, "--set", "loading.cycles=-1")
    with pytest.raises(shakedown.Error) as raised:
        shakedown.read_scene(scene, {"loading.cycels": 3})
    assert "did you mean cycles" in str(raised.value)
    assert str(raised.value) in cli_error(program, "dem", "check", scene,
                                          "--set", "loading.cycels=3")


def test_bad_model_raises_the_command_lines_message(tmp_path, examples, program):
    text = (examples / "iwan_3_surfaces.toml").read_text().replace(
        "[elasticity]", "[elasticity]\nshear_moduls = 1.0")
    bad = tmp_path / "bad_model.toml"
    bad.write_text(text)
    with pytest.raises(shakedown.Error) as raised:
        shakedown.read_model(bad)
    assert "unknown key elasticity.shear_moduls" in str(raised.value)
    assert str(raised.value) in cli_error(program, "model", "run", bad, "-o",
                                          tmp_path / "out.h5")


def test_bad_path_and_fit_file_raise_errors(tmp_path):
    with pytest.raises(shakedown.Error, match="amplitude = -1"):
        shakedown.parse_path('[path]\nkind = "cyclic"\np0 = 1.0\namplitude = -1.0\n'
                             'period = 1.0\ncycles = 2\n', "p.toml")
    with pytest.raises(shakedown.Error, match="p.toml"):
        shakedown.read_path(tmp_path / "p.toml")  # missing: named
    with pytest.raises(shakedown.Error, match="fit.toml"):
        shakedown.parse_fit("[fit]\nsurfaces = 0\n", "fit.toml", str(tmp_path))


def test_model_and_path_values(examples):
    model = shakedown.read_model(examples / "iwan_3_surfaces.toml")
    assert model.size == 3 and model.form == "stress"
    np.testing.assert_array_equal(model.radii, [1.75, 2.5, 3.0])
    assert model.moduli[-1] == 0.0
    assert shakedown.parse_model(model.to_toml(), "again").to_toml() == model.to_toml()
    path = shakedown.dem_path(p0=2.0, amplitude=0.5, period=10.0, cycles=3)
    p, q = path.values(np.array([0.0, 5.0, 10.0]))
    # q = (P0 Δσ / 4)(1 − cos 2πt/t0), p = P0 + q: 0 at t = 0 and t0, P0 Δσ / 2 at t0/2.
    np.testing.assert_allclose(q, [0.0, 0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(p, [2.0, 2.5, 2.0], atol=1e-15)
    assert path.p_control == "stress" and path.cycles == 3
    path.cycles = 5
    assert path.end_time == 50.0
    with pytest.raises(shakedown.Error):
        path.cycles = 0


def test_keys_list_the_reference():
    scene_keys = shakedown.keys("scene")
    assert scene_keys["loading.cycles"]["type"] == "integer"
    assert "surfaces.radius" in shakedown.keys("model")
    with pytest.raises(shakedown.Error, match="unknown kind"):
        shakedown.keys("scenes")
