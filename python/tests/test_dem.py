"""DEM runs and sweeps from Python: the run's tables, the file it writes, progress, Ctrl-C."""

import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import shakedown
from conftest import cli_error


@pytest.fixture
def quick(examples):
    # 100 disks, 2 cycles: the DEM at its smallest useful size.
    return shakedown.read_scene(examples / "quick_biaxial.toml",
                                {"loading.cycles": 2, "output.snapshot_every_cycles": 0})


def test_run_follows_the_applied_loading_and_reads_back(quick, tmp_path):
    seen = []
    out = tmp_path / "run.h5"
    r = shakedown.run_dem(quick, output=str(out), progress=seen.append)
    assert r["complete"] and not r["interrupted"] and r["cycles_done"] == 2
    assert [p["cycle"] for p in seen] == [1, 2]
    h = r["history"]
    # σ_2 = P0 [1 + (Δσ/2)(1 − cos 2πτ/t0)] on the top wall, σ_1 = P0 (docs/physics.md §2.4).
    tau = h["t"] - h["t"][0]
    p0, amplitude, period = quick.p0, quick.amplitude, quick.period
    expected = p0 * (1 + amplitude / 2 * (1 - np.cos(2 * np.pi * tau / period)))
    np.testing.assert_allclose(h["sigma2"], expected, rtol=1e-12)
    np.testing.assert_allclose(h["sigma1"], p0, rtol=1e-12)
    assert len(r["cycles"]["gamma"]) == 2
    back = shakedown.read_run(out)
    assert back["status"] == r["status"] and back["complete"]
    for table in ("history", "cycles"):
        for name, values in r[table].items():
            np.testing.assert_array_equal(back[table][name], values, err_msg=name)
    # The file is the one the model's DEM path is rebuilt from.
    path = shakedown.path_from_run(out)
    assert path.cycles == 2 and path.amplitude == amplitude


def press_ctrl_c_in_cycle_1(progress):
    if progress["cycle"] == 1:
        os.kill(os.getpid(), signal.SIGINT)


def test_ctrl_c_writes_the_run_marked_incomplete_then_raises(quick, tmp_path):
    # A loop over runs, as a study script has: Ctrl-C in the first run ends the loop there,
    # after the run has written its file marked incomplete, as `shakedown dem run` does.
    scene = quick.with_overrides({"loading.cycles": 50})
    out = tmp_path / "run.h5"
    done = []
    with pytest.raises(KeyboardInterrupt) as raised:
        for _ in range(3):
            done.append(shakedown.run_dem(scene, output=out, progress=press_ctrl_c_in_cycle_1))
    assert done == []
    assert str(raised.value).startswith("interrupted at cycle")
    assert f"{out} holds the cycles done, marked incomplete" in str(raised.value)
    back = shakedown.read_run(out)
    assert back["interrupted"] and not back["complete"]
    assert back["status"].startswith("interrupted at cycle")
    assert 1 <= back["cycles_done"] < 50
    # Python's own handler is back at the C level: the next Ctrl-C raises KeyboardInterrupt
    # (with the module's handler still installed it would only set a flag, and the sleep
    # would end).
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(2.0)


def test_a_sigint_handler_of_the_script_decides(quick):
    # A script that handles SIGINT itself (here: counts it and goes on) gets the stopped
    # run back, marked incomplete, instead of KeyboardInterrupt: its handler ran once.
    presses = []
    previous = signal.signal(signal.SIGINT, lambda number, frame: presses.append(number))
    try:
        r = shakedown.run_dem(quick.with_overrides({"loading.cycles": 50}),
                              progress=press_ctrl_c_in_cycle_1)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert presses == [signal.SIGINT]
    assert r["interrupted"] and not r["complete"] and r["cycles_done"] < 50


def test_a_failing_callback_stops_the_run_and_raises(quick):
    class Stop(Exception):
        pass

    def fail(progress):
        raise Stop(progress["cycle"])

    with pytest.raises(Stop):
        shakedown.run_dem(quick.with_overrides({"loading.cycles": 50}), progress=fail)


def test_sweep_of_two_samples(quick, tmp_path):
    folder = tmp_path / "sweep"
    runs_seen = set()
    s = shakedown.sweep(quick, [0.05, 0.2], str(folder), seeds=[1, 2], jobs=2,
                        progress=lambda p: runs_seen.add(p["run"]))
    assert not s["interrupted"] and runs_seen == {0, 1, 2, 3}
    assert [(r["seed"], r["amplitude"]) for r in s["runs"]] == [
        (1, 0.05), (1, 0.2), (2, 0.05), (2, 0.2)]
    for r in s["runs"]:
        assert r["complete"] and os.path.exists(r["output"])
        assert f"seed_{r['seed']}" in r["output"]
    assert s["summary"]["amplitude"].tolist() == [0.05, 0.2, 0.05, 0.2]
    assert s["ensemble"]["samples"].tolist() == [2.0, 2.0]
    regimes = shakedown.dem_regimes(s["finished"])
    assert regimes["amplitudes"]["amplitude"].tolist() == [0.05, 0.2]
    assert regimes["amplitudes"]["samples"].tolist() == [2.0, 2.0]
    assert len(regimes["runs"]) == 4
    # The sweep's folder stands for its runs, as in `shakedown dem limits`.
    from_folder = shakedown.dem_regimes([folder])
    assert [r["file"] for r in from_folder["runs"]] == [r["file"] for r in regimes["runs"]]


def test_sweep_checks_its_seeds_and_amplitudes_as_dem_sweep_does(quick, tmp_path):
    # Refused before any work, with the messages of --seeds and --amplitudes.
    folder = tmp_path / "sweep"
    with pytest.raises(shakedown.Error, match="seeds: seed 2 is given twice"):
        shakedown.sweep(quick, [0.05], folder, seeds=[1, 2, 2])
    with pytest.raises(shakedown.Error, match="amplitudes: 200 is not a number in 0 … 100"):
        shakedown.sweep(quick, [0.05, 200], folder)
    assert not folder.exists()


def test_sweep_claims_its_names_as_dem_sweep_does(quick, tmp_path, program):
    # A sample prepared into the sweep's folder, then loaded by the sweep into that folder:
    # its packing.h5 would be written over the input. Refused before any work, with the
    # command line's message.
    folder = tmp_path / "sweep"
    folder.mkdir()
    packing = folder / "packing.h5"
    subprocess.run([program, "dem", "prepare", str(quick.source), "-o", str(packing), "-q"],
                   check=True)
    before = packing.read_bytes()
    scene = quick.with_overrides({"preparation.from_file": str(packing)})
    with pytest.raises(shakedown.Error) as raised:
        shakedown.sweep(scene, [0.05, 0.2], folder)
    message = str(raised.value)
    assert f"the output {packing} is the input {packing}" in message
    cli = cli_error(program, "dem", "sweep", quick.source, "--set", "loading.cycles=2",
                    "--set", f"preparation.from_file={packing}", "--amplitudes", "0.05,0.2",
                    "-o", folder, "-q")
    assert message.replace("give another folder", "give another -o") in cli
    assert packing.read_bytes() == before
    assert sorted(p.name for p in folder.iterdir()) == ["packing.h5"]
    # An output folder that is a file is refused by name.
    with pytest.raises(shakedown.Error, match="is an existing file, not a folder"):
        shakedown.sweep(quick, [0.05], packing)


def test_ctrl_c_from_a_thread_stops_a_sweep_then_raises(quick, tmp_path):
    # SIGINT sent from another thread once the runs are going: every run stops and is written
    # marked incomplete, then the sweep raises.
    started = threading.Event()

    def press_ctrl_c():
        started.wait()
        os.kill(os.getpid(), signal.SIGINT)

    presser = threading.Thread(target=press_ctrl_c)
    presser.start()
    folder = tmp_path / "sweep"
    with pytest.raises(KeyboardInterrupt, match="the sweep into .* was interrupted"):
        shakedown.sweep(quick.with_overrides({"loading.cycles": 50}), [0.05, 0.2], folder,
                        jobs=2, progress=lambda p: started.set())
    presser.join()
    runs = sorted(folder.glob("dem_amp_*.h5"))
    assert runs
    for run in runs:
        back = shakedown.read_run(run)
        assert back["interrupted"] and not back["complete"] and back["cycles_done"] < 50
