"""shakedown from Python: the DEM, the nested-surface model and their calibration.

The functions are the libraries' own (the extension ``_shakedown``, built with pybind11):
input files are read and validated by the same readers as the command line, so a bad file
raises :class:`Error` with the message ``shakedown`` prints; tables come back as dicts of
numpy arrays, one per column, with their units beside them.

Inputs (overrides: a dict {"table.key": value}, applied as --set table.key=value is)
    read_scene(path, overrides=None) -> Scene     {"loading.cycles": 5}
    parse_scene(text, source, overrides) -> Scene
    Scene.with_overrides(dict) -> Scene, Scene.to_toml() -> str
    read_model(path, overrides=None) -> Model     {"elasticity.shear_modulus": 200}
    parse_model(text, source, overrides)
    read_path(path, overrides=None) -> Path       {"path.cycles": 20}
    parse_path(text, source, directory, overrides)
    dem_path(p0, amplitude, period, cycles), path_from_run(h5)
    read_fit(path, overrides=None) -> FitSpec     {"parameters.recall.bounds": [0, 1]}
    parse_fit(text, source, directory, overrides)
    keys(kind) -> {"table.key": {type, default, allowed, meaning}}

The model
    run_model(model, path, integrator=None, output=None, ...) -> {history, cycles, units, ...}
    read_model_run(path) -> run_model's structure, from a model run file
    classify_model(model, path) -> {regime, clear, reason, response, ...}
    model_limits(model, p0, period, ...) -> {elastic, shakedown, ratcheting, collapse,
                                             melan_*, samples, ...}
    melan_check(model, path) -> {verdict, margin, explanation, ...}
    model_rates(model, p0, period, cycles, amplitudes) -> the model's regime-map curve

The DEM
    run_dem(scene, output=None, progress=None) -> {history, cycles, units, status, ...}
    sweep(scene, amplitudes, folder, seeds=None, jobs=0, progress=None) -> {runs, summary, ...}
    read_run(path) -> run_dem's structure, from a run file
    dem_regimes(run_files_or_folders) -> {runs, amplitudes, onsets, ...}

Calibration
    fit(spec_or_path, output=None, limit_samples=20, progress=None, start_from=None)
        -> {parameters, misfit, validation_misfit, dem_limits, model_limits, report, ...}
    read_report(folder_or_json) -> the same structure, from a report folder

Long calls release the GIL. Ctrl-C stops them as it stops the command line (a DEM or model
run writes its file marked incomplete, a fit its report of the best point so far, marked
interrupted), then raises KeyboardInterrupt: a loop over runs ends there. Python's own
SIGINT handler decides: one a script installs (signal.signal) that raises nothing gets the
call's result back, marked interrupted.
"""

import functools as _functools
import json as _json
import os as _os

from . import _shakedown
from ._shakedown import (  # noqa: F401  (the public names)
    Error,
    FitSpec,
    Model,
    NumericalFailure,
    Path,
    Scene,
    __version__,
    classify_model,
    dem_path,
    keys,
    melan_check,
    model_limits,
    model_rates,
    parse_fit,
    parse_model,
    parse_path,
    parse_scene,
)


def _fspath(value):
    return None if value is None else _os.fspath(value)


def _with_paths(function, positions=(), names=()):
    """`function` taking str or os.PathLike (pathlib.Path) for its file arguments."""
    @_functools.wraps(function)
    def call(*args, **kwargs):
        args = [_fspath(a) if i in positions else a for i, a in enumerate(args)]
        for name in names:
            if name in kwargs:
                kwargs[name] = _fspath(kwargs[name])
        return function(*args, **kwargs)
    return call


read_scene = _with_paths(_shakedown.read_scene, (0,), ("path",))
read_model = _with_paths(_shakedown.read_model, (0,), ("path",))
read_path = _with_paths(_shakedown.read_path, (0,), ("path",))
read_fit = _with_paths(_shakedown.read_fit, (0,), ("path",))
read_run = _with_paths(_shakedown.read_run, (0,), ("path",))
read_model_run = _with_paths(_shakedown.read_model_run, (0,), ("path",))
path_from_run = _with_paths(_shakedown.path_from_run, (0,), ("run_file",))
run_dem = _with_paths(_shakedown.run_dem, (1,), ("output",))
run_model = _with_paths(_shakedown.run_model, (), ("output",))
sweep = _with_paths(_shakedown.sweep, (2,), ("folder",))


@_functools.wraps(_shakedown.dem_regimes)
def dem_regimes(run_files):
    return _shakedown.dem_regimes([_os.fspath(f) for f in run_files])


def _report_view(report):
    """The parts of a report (report.json's structure) a script reaches for first, with the
    whole report under "report"."""
    fit = report.get("fit") or {}
    parameters = {p["name"]: p["value"] for p in fit.get("parameters", [])}
    std_errors = {p["name"]: p.get("std_error") for p in fit.get("parameters", [])
                  if p.get("fitted")}
    return {
        "status": report.get("status"),
        "interrupted": report.get("interrupted", False),
        "fit_status": fit.get("status"),
        "parameters": parameters,
        "std_errors": std_errors,
        "misfit": fit.get("misfit"),
        "validation_misfit": fit.get("validation_misfit"),
        "relative_misfit": fit.get("relative_misfit"),
        "validation_relative_misfit": fit.get("validation_relative_misfit"),
        "runs": [{k: r.get(k) for k in ("file", "amplitude", "role", "misfit",
                                        "relative_misfit", "misfit_by_measure")}
                 for r in report.get("runs", [])],
        "model_toml": report.get("model_toml"),
        "answer": report.get("answer"),
        "dem_limits": report.get("dem_limits"),
        "model_limits": report.get("model_limits"),
        "report": report,
    }


def fit(spec, output=None, limit_samples=20, progress=None, start_from=None):
    """Fits the model to a fit file's DEM runs and judges it on its validation runs, as
    ``shakedown fit`` does: then the DEM's limits, the fitted model's limits (with their
    spread over ``limit_samples`` parameter samples; None: no limits) and its rate curve.

    ``spec`` is a FitSpec or the path of a fit file. With ``output`` the report folder is
    written there (report.html, report.md, report.json, the plots, model.toml).
    ``progress({evaluation, seconds, misfit, best, stage})`` follows the optimiser.
    ``start_from`` (an earlier fit's report folder or report.json) starts every fitted
    parameter at its best point, as ``fit --start-from`` does. The chain is the command
    line's own (pipeline::run_fit): the same fit file gives the same report.

    Returns {status, interrupted, fit_status, parameters: {name: value}, std_errors,
    misfit, validation_misfit, relative_misfit, validation_relative_misfit, runs: [{file,
    amplitude, role, misfit, …}], model_toml, answer, dem_limits, model_limits, report:
    report.json's whole structure}; read_report() gives the same from a report folder. fit()
    adds ``messages`` (the lines ``shakedown fit`` prints, warnings included) and ``folder``
    (where the report went: output, or output.incomplete beside a complete report; None).

    Ctrl-C ends the optimiser at its best point, writes the report (with ``output``) marked
    interrupted, then raises KeyboardInterrupt.
    """
    if not isinstance(spec, FitSpec):
        spec = read_fit(_os.fspath(spec))
    samples = -1 if limit_samples is None else int(limit_samples)
    text, messages, folder = _shakedown._fit(spec, _fspath(output), samples, _fspath(start_from),
                                             progress)
    result = _report_view(_json.loads(text))
    result["messages"] = messages
    result["folder"] = folder
    return result


def read_report(path):
    """A report folder of ``shakedown fit`` or ``demo`` (or its report.json) read into the
    structure fit() returns."""
    path = _os.fspath(path)
    if _os.path.isdir(path):
        path = _os.path.join(path, "report.json")
    with open(path, encoding="utf-8") as f:
        return _report_view(_json.load(f))
