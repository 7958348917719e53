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


CYCLIC = ('[path]\nkind = "cyclic"\np0 = 1.0\namplitude = 0.5\nperiod = 1.0\n'
          'cycles = 2\n')


def test_bad_path_and_fit_file_raise_errors(tmp_path):
    # The range error names the file, line and column, the key and the allowed range.
    with pytest.raises(shakedown.Error) as raised:
        shakedown.parse_path(CYCLIC.replace("amplitude = 0.5", "amplitude = -1.0"), "p.toml")
    assert str(raised.value) == "p.toml:4:13: path.amplitude = -1 is out of range: allowed ≥ 0"
    with pytest.raises(shakedown.Error, match="p.toml"):
        shakedown.read_path(tmp_path / "p.toml")  # missing: named
    with pytest.raises(shakedown.Error, match="fit.toml"):
        shakedown.parse_fit("[fit]\nsurfaces = 0\n", "fit.toml", str(tmp_path))


def test_model_overrides_are_the_command_lines(tmp_path, examples, program):
    model_file = examples / "iwan_3_surfaces.toml"
    model = shakedown.read_model(model_file, {"elasticity.shear_modulus": 350,
                                              "model.name": "stiffer"})
    assert model.shear_modulus == 350.0 and model.name == "stiffer"
    assert model.bulk_modulus == shakedown.read_model(model_file).bulk_modulus
    assert shakedown.parse_model(model_file.read_text(), "m.toml",
                                 {"surfaces.recall": [0, 0, 0]}).recall.tolist() == [0, 0, 0]
    out = tmp_path / "out.h5"
    for overrides, flag in [({"elasticity.shear_moduls": 1}, "elasticity.shear_moduls=1"),
                            ({"model.form": "strain"}, "model.form=strain"),
                            ({"elasticity": 1}, "elasticity=1")]:
        with pytest.raises(shakedown.Error) as raised:
            shakedown.read_model(model_file, overrides)
        assert f'override "{flag}"' in str(raised.value)
        assert str(raised.value) in cli_error(program, "model", "run", model_file, "--set", flag,
                                              "-o", out)
    assert not out.exists()


def test_path_overrides(tmp_path, examples):
    path = shakedown.parse_path(CYCLIC, "p.toml", ".", {"path.cycles": 7, "path.amplitude": 0.25})
    assert path.cycles == 7 and path.amplitude == 0.25
    with pytest.raises(shakedown.Error) as raised:
        shakedown.parse_path(CYCLIC, "p.toml", ".", {"path.cycles": 0})
    assert str(raised.value) == ('p.toml, override "path.cycles=0": path.cycles = 0 is out of '
                                 'range: allowed 1 … 100000000')
    with pytest.raises(shakedown.Error, match=r"unknown key path.cycels.*did you mean cycles"):
        shakedown.parse_path(CYCLIC, "p.toml", ".", {"path.cycels": 3})
    # A table path's file is resolved beside the path file, overridden or not; one that asks
    # for more cycles than the table holds is refused by name.
    table = shakedown.read_path(examples / "strain_cycles.toml", {"path.cycles": 2})
    assert table.cycles == 2
    with pytest.raises(shakedown.Error, match="strain_cycles.csv: the path table ends"):
        shakedown.read_path(examples / "strain_cycles.toml", {"path.cycles": 5})


def test_fit_file_overrides_reach_arrays_and_parameter_tables(tmp_path, examples, program):
    # The parser only needs the run files to exist: the scene file stands in for one.
    fit_file = tmp_path / "fit.toml"
    fit_file.write_text(f"""[fit]
runs = ["{examples / 'quick_biaxial.toml'}"]
surfaces = 4
[parameters.shear_modulus]
bounds = [0.005, 0.5]
[parameters.bulk_modulus]
value = 0.08
[parameters.radius_min]
value = 1e-6
[parameters.radius_max]
value = 1e-4
[parameters.modulus_max]
value = 0.1
[parameters.modulus_min]
value = 1e-3
""")
    spec = shakedown.read_fit(fit_file, {"optimizer.max_evaluations": 17,
                                         "parameters.recall.bounds": (0.0, 0.5),
                                         "parameters.shear_modulus.bounds": np.array([0.01, 0.2]),
                                         "fit.validation": [str(examples / "demo.toml")]})
    assert spec.max_evaluations == 17
    assert spec.validation_runs == [str(examples / "demo.toml")]
    recall = spec.parameters["recall"]
    assert recall["fitted"] and (recall["lower"], recall["upper"]) == (0.0, 0.5)
    g = spec.parameters["shear_modulus"]
    assert (g["lower"], g["upper"]) == (0.01, 0.2)
    for overrides, flag in [({"optimizer.max_evaluations": 0}, "optimizer.max_evaluations=0"),
                            ({"parameters.shear_modulas.value": 1},
                             "parameters.shear_modulas.value=1")]:
        with pytest.raises(shakedown.Error) as raised:
            shakedown.read_fit(fit_file, overrides)
        assert f'override "{flag}"' in str(raised.value)
        assert str(raised.value) in cli_error(program, "fit", fit_file, "--set", flag, "-o",
                                              tmp_path / "report")
    with pytest.raises(shakedown.Error, match="did you mean parameters.shear_modulus"):
        shakedown.read_fit(fit_file, {"parameters.shear_modulas.value": 1})
    with pytest.raises(TypeError, match="override fit.surfaces"):
        shakedown.read_fit(fit_file, {"fit.surfaces": object()})
    assert not (tmp_path / "report").exists()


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
    with pytest.raises(shakedown.Error, match=r"Path.cycles = 0 \(DEM biaxial path.*1 … 100000000"):
        path.cycles = 0
    # A table path is not extended past its table: refused, naming the table's file.
    table = shakedown.read_path(examples / "strain_cycles.toml")
    with pytest.raises(shakedown.Error, match=r"Path.cycles = 5 \(.*strain_cycles.csv\): the "
                                              "path table ends at t = 4"):
        table.cycles = 5
    assert table.cycles == 4


def test_keys_list_the_reference():
    scene_keys = shakedown.keys("scene")
    assert scene_keys["loading.cycles"]["type"] == "integer"
    assert "surfaces.radius" in shakedown.keys("model")
    with pytest.raises(shakedown.Error, match="unknown kind"):
        shakedown.keys("scenes")
