"""The Python package against the CLI and the model's rules."""

import os
import subprocess
import threading
import time

import numpy as np
import pytest

import mbd

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
SDOF = os.path.join(ROOT, "generated", "models", "sdof_amb.mbd")


def test_check_gives_diagnostics_and_raises_on_errors():
    assert mbd.check(SDOF) == []
    with pytest.raises(mbd.ModelError) as caught:
        mbd.check("model m\nbody b { mass = -1, inertia = diag(1, 1, 1) }\n")
    (d,) = [d for d in caught.value.diagnostics if d.error]
    assert d.code == "E0401" and d.line == 2 and "mass" in d.message
    assert "E0401" in d.rendered
    with pytest.raises(FileNotFoundError):
        mbd.check("no/such/model.mbd")


def test_params_outputs_and_rules():
    model = mbd.Model.compiled("sdof_amb")
    assert "x" in model.outputs
    value, default, unit, doc = model.params["m"]
    assert value == default
    model.set(m=60)
    assert model.params["m"][0] == 60
    with pytest.raises(ValueError, match="mass"):
        model.set(m=-5)
    assert model.params["m"][0] == 60


def test_a_run_equals_the_clis_to_the_last_digit(tmp_path):
    model = mbd.Model.compiled("sdof_amb")
    model.set(m=60)
    run = model.simulate(0.2, dt_out=1e-3)
    cli = os.environ.get("MBD_BIN")
    if cli is None:
        pytest.skip("MBD_BIN (the mbd binary) not set: .ci/python sets it")
    csv = tmp_path / "sdof.csv"
    subprocess.run(
        [cli, "simulate", "sdof_amb", "--t-end", "0.2", "--dt-out", "1e-3",
         "--set", "m=60", "--out", str(csv)],
        check=True, capture_output=True,
    )
    lines = csv.read_text().splitlines()
    header = lines[0].split(",")
    rows = np.array([[float(v) for v in l.split(",")] for l in lines[1:]])
    assert header[1:] == run["names"]
    assert np.array_equal(rows[:, 0], run["t"])
    assert np.array_equal(rows[:, 1:], run["outputs"])


def test_a_failed_run_keeps_its_rows():
    model = mbd.Model.compiled("sdof_amb")
    with pytest.raises(mbd.SimulationError) as caught:
        model.simulate(1.0, dt_out=1e-3, max_steps=20)
    result = caught.value.result
    assert 0 < len(result["t"]) < 1001
    assert result["outputs"].shape == (len(result["t"]), len(result["names"]))


def test_a_long_run_is_interrupted_by_ctrl_c():
    model = mbd.Model.compiled("maglev_pump")
    # A Ctrl-C 0.5 s into a run of many seconds.
    threading.Timer(0.5, lambda: os.kill(os.getpid(), 2)).start()
    started = time.time()
    with pytest.raises(KeyboardInterrupt) as caught:
        model.simulate(100.0, dt_out=1e-2)
    assert time.time() - started < 10
    result = caught.value.result
    assert 0 < result["t"][-1] < 100.0
