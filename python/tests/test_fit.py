"""A fit from a fit file, and the report it writes read back into the same structure."""

import math
import os
import signal
import subprocess

import pytest

import shakedown


@pytest.fixture(scope="module")
def runs(tmp_path_factory, examples):
    scene = shakedown.read_scene(examples / "quick_biaxial.toml",
                                 {"loading.cycles": 4, "output.snapshot_every_cycles": 0})
    folder = tmp_path_factory.mktemp("fit") / "sweep"
    return shakedown.sweep(scene, [0.05, 0.1, 0.2], str(folder), jobs=2)["finished"]


def fit_file(folder, runs):
    text = f"""
[fit]
runs = ["{runs[0]}", "{runs[2]}"]
validation = ["{runs[1]}"]
surfaces = 4
[parameters.shear_modulus]
bounds = [0.005, 0.5]
[parameters.bulk_modulus]
value = 0.08
[parameters.radius_min]
bounds = [1e-9, 1e-5]
[parameters.radius_max]
bounds = [3e-5, 1e-3]
[parameters.modulus_max]
bounds = [5e-3, 1.0]
[parameters.modulus_min]
bounds = [1e-5, 4e-3]
[parameters.recall]
value = 0.0
[optimizer]
max_evaluations = 60
max_seconds = 30.0
"""
    path = folder / "fit.toml"
    path.write_text(text)
    return path


def test_fit_returns_parameters_misfits_and_limits(tmp_path, runs):
    spec = shakedown.read_fit(fit_file(tmp_path, runs))
    assert spec.fit_runs == [runs[0], runs[2]] and spec.parameters["shear_modulus"]["fitted"]
    points = []
    result = shakedown.fit(spec, output=tmp_path / "report", limit_samples=0,
                           progress=points.append)
    assert result["fit_status"] in ("converged", "max evaluations")
    assert 0 < len(points) <= 60 and points[-1]["best"] == pytest.approx(result["misfit"])
    g = result["parameters"]["shear_modulus"]
    assert 0.005 <= g <= 0.5 and result["parameters"]["bulk_modulus"] == 0.08
    assert math.isfinite(result["misfit"]) and math.isfinite(result["validation_misfit"])
    assert [r["role"] for r in result["runs"]] == ["fitting", "validation", "fitting"]
    assert "ratcheting" in result["model_limits"]["best"]
    assert result["dem_limits"]["amplitudes"]
    # The report folder holds the same answer, read back into the same structure.
    back = shakedown.read_report(tmp_path / "report")
    assert back["parameters"] == result["parameters"]
    assert back["misfit"] == result["misfit"]
    assert back["model_limits"]["best"] == result["model_limits"]["best"]
    model = shakedown.parse_model(back["model_toml"], "report")
    assert model.shear_modulus == g
    assert result["folder"] == str(tmp_path / "report")
    assert "2 fitting and 1 validation runs, 4 surfaces" in result["messages"]


def without_timings(value):
    """`value` (report.json's structure) without its wall-clock times, which no two runs share."""
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if "seconds" not in k}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


def test_the_command_line_and_python_give_the_same_report(tmp_path, runs, program):
    # One chain (pipeline::run_fit) behind both: the same fit file, with the same override,
    # gives the same fit, misfits, DEM limits and runs, bit for bit.
    path = fit_file(tmp_path, runs)
    subprocess.run([program, "fit", str(path), "--set", "optimizer.max_evaluations=30",
                    "--no-limits", "-q", "-o", str(tmp_path / "cli")], check=True,
                   capture_output=True)
    cli = shakedown.read_report(tmp_path / "cli")["report"]
    ours = shakedown.fit(shakedown.read_fit(path, {"optimizer.max_evaluations": 30}),
                         output=tmp_path / "python", limit_samples=None)["report"]
    assert ours["fit"]["evaluations"] <= 30
    for key in ("fit", "dem_limits", "runs", "model_toml", "status"):
        assert without_timings(ours[key]) == without_timings(cli[key]), key
    assert "model_limits" not in ours or not ours["model_limits"]


def test_ctrl_c_writes_the_report_of_the_best_point_then_raises(tmp_path, runs):
    def press_ctrl_c(point):
        if point["evaluation"] == 5:
            os.kill(os.getpid(), signal.SIGINT)

    report = tmp_path / "report"
    with pytest.raises(KeyboardInterrupt) as raised:
        shakedown.fit(fit_file(tmp_path, runs), output=report, limit_samples=0,
                      progress=press_ctrl_c)
    assert f"the report of the best point so far is in {report}" in str(raised.value)
    stopped = shakedown.read_report(report)
    assert stopped["interrupted"] and stopped["fit_status"] == "interrupted"
    assert stopped["report"]["fit"]["evaluations"] < 60
    assert math.isfinite(stopped["misfit"]) and "shear_modulus" in stopped["parameters"]
    # The fit continues from there (fit --start-from): its first evaluation is that point.
    points = []
    again = shakedown.fit(shakedown.read_fit(fit_file(tmp_path, runs),
                                             {"optimizer.max_evaluations": 5}),
                          limit_samples=None, start_from=report, progress=points.append)
    assert points[0]["misfit"] == pytest.approx(stopped["misfit"], rel=1e-12)
    assert again["misfit"] <= stopped["misfit"]
    assert any("started from the best point" in n for n in again["report"]["notes"])


def test_a_script_that_handles_sigint_gets_the_best_point_back(tmp_path, runs):
    def press_ctrl_c(point):
        if point["evaluation"] == 5:
            os.kill(os.getpid(), signal.SIGINT)

    previous = signal.signal(signal.SIGINT, lambda number, frame: None)
    try:
        result = shakedown.fit(fit_file(tmp_path, runs), limit_samples=0, progress=press_ctrl_c)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert result["interrupted"] and result["fit_status"] == "interrupted"
    assert result["report"]["fit"]["evaluations"] < 60
    assert math.isfinite(result["misfit"]) and "shear_modulus" in result["parameters"]
    assert result["folder"] is None
