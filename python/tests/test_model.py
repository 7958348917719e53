"""The model from Python, checked against the closed forms of the Iwan / Mróz model
(docs/physics.md §3): stress form, no recall, constant moduli."""

import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import shakedown


@pytest.fixture
def iwan(examples):
    # G = 175, R = 1.75, 2.5, 3.0 (R_3 the failure surface), in units "1".
    return shakedown.read_model(examples / "iwan_3_surfaces.toml")


def test_elastic_run_follows_the_shear_modulus(iwan):
    # Δσ = 2 at P0 = 1: q_max = P0 Δσ / 2 = 1 < R_1, so γ = q / G throughout, exactly.
    path = shakedown.dem_path(1.0, 2.0, 1.0, 4)
    r = shakedown.run_model(iwan, path, samples_per_cycle=50)
    assert r["complete"] and r["integrator"] == "exact" and r["cycles_done"] == 4
    h = r["history"]
    assert isinstance(h["gamma"], np.ndarray) and h["gamma"].dtype == np.float64
    np.testing.assert_allclose(h["gamma"], h["q"] / 175.0, rtol=1e-12, atol=1e-15)
    assert h["q"].max() == pytest.approx(1.0, rel=1e-12)
    assert len(r["cycles"]["gamma"]) == 4
    assert r["units"]["history"]["gamma"] == "1"


def test_a_model_run_file_holds_the_returned_tables(iwan, tmp_path):
    h5py = pytest.importorskip("h5py")
    out = tmp_path / "model_run.h5"
    r = shakedown.run_model(iwan, shakedown.dem_path(1.0, 5.0, 1.0, 3), output=out)
    assert r["output"] == str(out)
    with h5py.File(out, "r") as f:
        for name, values in r["cycles"].items():
            np.testing.assert_array_equal(f["cycles"][name][()].ravel(), values, err_msg=name)
        assert f["meta"].attrs["status"] == r["message"]


def test_a_model_run_file_reads_back_into_the_same_structure(iwan, tmp_path):
    # q_max = 2.5 > R_1: three elastic-plastic cycles, complete; then the same path with
    # collapse_strain below the γ ≈ 0.02 of cycle 1, a collapse by the strain cap, whose flag
    # the file must keep too.
    path = shakedown.dem_path(1.0, 5.0, 1.0, 3)
    for name, collapse_strain, status in [("complete", 0.5, "complete"),
                                          ("capped", 0.01, "collapse")]:
        out = tmp_path / f"{name}.h5"
        r = shakedown.run_model(iwan, path, output=out, samples_per_cycle=20,
                                collapse_strain=collapse_strain)
        assert r["status"] == status and r["strain_limit"] == (status == "collapse")
        back = shakedown.read_model_run(out)
        for key in ("status", "message", "complete", "interrupted", "cycles_done", "integrator",
                    "strain_limit", "steps", "events", "wall_seconds", "units", "output"):
            assert back[key] == r[key], key
        for table in ("history", "cycles"):
            assert list(back[table]) == list(r[table])
            for column, values in r[table].items():
                np.testing.assert_array_equal(back[table][column], values, err_msg=column)
        assert back["model"].to_toml() == iwan.to_toml()
        assert (back["p0"], back["amplitude"], back["period"]) == (1.0, 5.0, 1.0)
        assert back["cycles_requested"] == 3 and back["path"].startswith("DEM biaxial path")
    assert len(back["history"]["t"]) > 0 and r["cycles_done"] == 0
    with pytest.raises(shakedown.Error, match="missing.h5"):
        shakedown.read_model_run(tmp_path / "missing.h5")


def test_a_run_takes_a_copy_of_its_path(examples, tmp_path):
    # The main thread changes the Path while a run of it goes on in another thread: the run,
    # and the file it writes afterwards, keep the path as it was when the call began. The
    # call holds <output>.lock from its start (after copying its arguments) to its end.
    model = shakedown.read_model(examples / "model_10_surfaces.toml")
    path = shakedown.dem_path(6e-4, 0.1, 1000.0, 1000)
    out = tmp_path / "copy.h5"
    result = {}

    def run():
        result.update(shakedown.run_model(model, path, integrator="cvode-bdf",
                                          samples_per_cycle=0, output=out))

    worker = threading.Thread(target=run)
    worker.start()
    lock = tmp_path / "copy.h5.lock"
    while worker.is_alive() and not lock.exists():
        time.sleep(0.001)
    path.cycles = 1
    worker.join()
    assert result["complete"] and result["cycles_done"] == 1000
    assert shakedown.read_model_run(out)["cycles_requested"] == 1000
    assert path.cycles == 1


def test_ctrl_c_writes_the_model_run_marked_incomplete_then_raises(examples, tmp_path):
    # SIGINT from another thread once the run holds its output's lock: the run stops at its
    # next stop time, its file is written as interrupted, and the call raises.
    model = shakedown.read_model(examples / "model_10_surfaces.toml")
    path = shakedown.dem_path(6e-4, 0.1, 1000.0, 100000)
    out = tmp_path / "stopped.h5"
    lock = tmp_path / "stopped.h5.lock"

    def press_ctrl_c():
        while not lock.exists():
            time.sleep(0.001)
        os.kill(os.getpid(), signal.SIGINT)

    presser = threading.Thread(target=press_ctrl_c)
    presser.start()
    with pytest.raises(KeyboardInterrupt) as raised:
        shakedown.run_model(model, path, integrator="cvode-bdf", samples_per_cycle=0, output=out)
    presser.join()
    assert f"{out} holds the run, marked incomplete" in str(raised.value)
    back = shakedown.read_model_run(out)
    assert back["status"] == "interrupted" and back["interrupted"] and not back["complete"]
    assert back["cycles_done"] < 100000 and back["cycles_requested"] == 100000


def test_limits_are_the_closed_forms(iwan):
    # Mróz, stress form on the DEM path: elastic up to 2 R_1 / P0 = 3.5, collapse at
    # 2 R_n / P0 = 6 (q_max reaches the failure surface); bracket width 1e-3 relative.
    limits = shakedown.model_limits(iwan, p0=1.0, period=1.0, amplitude_min=0.1,
                                    amplitude_max=100.0, max_cycles=40)
    assert limits["elastic"]["found"]
    assert limits["elastic"]["estimate"] == pytest.approx(3.5, rel=2e-3)
    assert limits["collapse"]["estimate"] == pytest.approx(6.0, rel=2e-3)
    assert limits["samples"]["amplitude"].size == limits["evaluations"]


def test_melan_and_classification(iwan):
    below = shakedown.dem_path(1.0, 3.0, 1.0, 1)   # q range 1.5 < 2 R_1
    above = shakedown.dem_path(1.0, 6.5, 1.0, 1)   # q_max 3.25 > R_n
    assert shakedown.melan_check(iwan, below)["verdict"] == "elastic shakedown guaranteed"
    assert shakedown.melan_check(iwan, above)["verdict"] == "failure surface reached"
    assert shakedown.classify_model(iwan, below)["regime"] == "elastic"


def test_rate_curve_by_the_dem_rules(iwan):
    curve = shakedown.model_rates(iwan, 1.0, 1.0, 6, [1.0, 2.0, 6.5])
    # Elastic below 2 R_1 / P0: no ratchet at all; beyond the failure surface: collapse.
    assert curve["rate"][0] == 0.0 and curve["rate"][1] == 0.0
    assert curve["collapsed"][2] == 1.0


def test_a_model_run_releases_the_gil(examples):
    model = shakedown.read_model(examples / "model_10_surfaces.toml")
    path = shakedown.dem_path(6e-4, 0.1, 1000.0, 1000)
    result = {}

    def run():
        result.update(shakedown.run_model(model, path, integrator="cvode-bdf",
                                          samples_per_cycle=0))

    worker = threading.Thread(target=run)
    last, gap = time.perf_counter(), 0.0
    worker.start()
    while worker.is_alive():
        now = time.perf_counter()
        gap, last = max(gap, now - last), now
    worker.join()
    assert result["complete"] and result["wall_seconds"] > 0.2
    # The main thread ran Python while the run held no GIL: with the GIL held it would stop
    # for the whole run.
    assert gap < 0.5 * result["wall_seconds"]


def test_ctrl_c_stops_a_limit_search_with_keyboard_interrupt(iwan):
    def press_ctrl_c(amplitude, regime, evaluations):
        if evaluations == 2:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt, match="interrupted during the limit search"):
        shakedown.model_limits(iwan, 1.0, 1.0, amplitude_min=0.1, amplitude_max=100.0,
                               max_cycles=40, progress=press_ctrl_c)
    # Python's own handler is back at the C level: the next Ctrl-C raises KeyboardInterrupt
    # (with the module's handler still installed it would only set a flag, and the sleep
    # would end).
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(2.0)


def test_ctrl_c_stops_the_calls_on_other_threads_too(examples, iwan, tmp_path):
    # A model run in a worker thread, a limit search on the main thread whose callback
    # presses Ctrl-C: the search raises, the worker's run returns stopped and marked.
    model = shakedown.read_model(examples / "model_10_surfaces.toml")
    path = shakedown.dem_path(6e-4, 0.1, 1000.0, 100000)
    out = tmp_path / "worker.h5"
    result = {}

    def run():
        result.update(shakedown.run_model(model, path, integrator="cvode-bdf",
                                          samples_per_cycle=0, output=out))

    def press_ctrl_c(amplitude, regime, evaluations):
        if evaluations == 2:
            os.kill(os.getpid(), signal.SIGINT)

    worker = threading.Thread(target=run)
    worker.start()
    while worker.is_alive() and not (tmp_path / "worker.h5.lock").exists():
        time.sleep(0.001)
    with pytest.raises(KeyboardInterrupt, match="interrupted during the limit search"):
        shakedown.model_limits(iwan, 1.0, 1.0, amplitude_min=0.1, amplitude_max=100.0,
                               max_cycles=40, progress=press_ctrl_c)
    worker.join()
    assert result["interrupted"] and result["status"] == "interrupted"
    assert result["cycles_done"] < 100000
    assert shakedown.read_model_run(out)["interrupted"]


def test_a_callback_that_raises_stops_only_its_own_call(examples, iwan):
    # Each call has its own stop flag: a limit search whose callback raises stops, a model
    # run in another thread goes on to the end.
    model = shakedown.read_model(examples / "model_10_surfaces.toml")
    path = shakedown.dem_path(6e-4, 0.1, 1000.0, 1000)
    result = {}

    def run():
        result.update(shakedown.run_model(model, path, integrator="cvode-bdf",
                                          samples_per_cycle=0))

    def fail(amplitude, regime, evaluations):
        raise ValueError("stop here")

    worker = threading.Thread(target=run)
    worker.start()
    with pytest.raises(ValueError, match="stop here"):
        shakedown.model_limits(iwan, 1.0, 1.0, amplitude_min=0.1, amplitude_max=100.0,
                               max_cycles=40, progress=fail)
    worker.join()
    assert result["complete"] and not result["interrupted"]


def test_first_arrays_in_two_threads_at_once_do_not_deadlock(examples):
    # In a fresh interpreter: two threads make their first numpy arrays at the same time
    # (pybind11's one-time numpy set-up deadlocked there before the module made one at import).
    script = f"""
import threading, shakedown
model = shakedown.read_model({str(examples / "model_10_surfaces.toml")!r})
path = shakedown.dem_path(6e-4, 0.1, 1000.0, 5)
threads = [threading.Thread(target=lambda: shakedown.run_model(model, path)) for _ in range(2)]
for t in threads: t.start()
for t in threads: t.join()
print("done")
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "done"
