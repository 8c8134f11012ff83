"""Hardening II (issue 23) in Python: the command line's checks, no crash on bad dicts, Ctrl-C everywhere."""
import re
import signal
import subprocess
import sys
import time

import pytest

import pystarsim as ps
from conftest import run_cli

BAD = {
    "frames": [0, -1, 1000001, 2**63, "abc", 2.5],
    "attitudes": [0, -1, 2**63, "abc", 2.5],
    "seed": [-1, 2**63, 2**64 + 5, "abc", 2.5],
    "formats": ["bmp", "exr,,fits", "", ["fits", "tiff"]],
}


def cli_text(v):
    return ",".join(v) if isinstance(v, list) else str(v)


def after_origin(msg):
    # "--frames 0: key ..." (CLI) and "frames=0: key ..." (Python) name the option each in its own way.
    return msg.split(": ", 1)[1] if ": " in msg else msg


def test_every_key_option_is_refused_alike_by_the_command_line_and_python(cli, tmp_path):
    tried = 0
    for command, kw, option, key in ps._core._key_options():
        for v in BAD[kw]:
            rc, _, err = run_cli(cli, command, "--" + option, cli_text(v), "--out", tmp_path / "cli", check=False)
            assert rc == 2, (command, option, v, err)
            line = [l for l in err.splitlines() if l.startswith("starsim: error: ")][-1][len("starsim: error: "):]
            with pytest.raises(ps.InputError) as e:
                ps.run(command, out=tmp_path / "py", **{kw: v})
            assert after_origin(str(e.value)) == after_origin(line), (command, kw, v)
            assert "key '%s'" % key in line or "empty entry" in line, line
            assert not (tmp_path / "cli").exists() and not (tmp_path / "py").exists()
            tried += 1
    # The options every command has, and microstep's frames format.
    for command in ("render", "microstep", "starmap", "attitude", "fieldgrid"):
        for v in [-1, 1025, 2**70, "abc", 2.5]:
            rc, _, err = run_cli(cli, command, "--threads", cli_text(v), "--out", tmp_path / "cli", check=False)
            assert rc == 2, (command, v, err)
            line = [l for l in err.splitlines() if l.startswith("starsim: error: ")][-1][len("starsim: error: "):]
            with pytest.raises(ps.InputError) as e:
                ps.run(command, out=tmp_path / "py", threads=v)
            assert after_origin(str(e.value)) == after_origin(line), (command, v)
            tried += 1
    for v in ["bmp", "FITS", "fits,png"]:
        rc, _, err = run_cli(cli, "microstep", "--frames", v, "--out", tmp_path / "cli", check=False)
        line = [l for l in err.splitlines() if l.startswith("starsim: error: ")][-1][len("starsim: error: "):]
        with pytest.raises(ps.InputError) as e:
            ps.run("microstep", out=tmp_path / "py", frames_format=v)
        assert rc == 2 and after_origin(str(e.value)) == after_origin(line), (v, line, str(e.value))
        tried += 1
    assert not (tmp_path / "cli").exists() and not (tmp_path / "py").exists()
    assert tried >= 60


def test_python_options_are_recorded_as_the_command_line_records_them(tmp_path):
    r = ps.run("render", out=tmp_path / "r", frames=1, seed=77, formats=["fits"])
    text = (tmp_path / "r" / "scenario.toml").read_text()
    assert "frames = 1" in text and "seed = 77" in text
    import json
    line = json.loads((tmp_path / "r" / "starsim-run.json").read_text())["command_line"]
    assert line == ["starsim", "render", "--frames", "1", "--seed", "77", "--format", "fits"]
    assert r.out == str(tmp_path / "r")


def test_a_dict_that_holds_itself_or_nests_too_deep_is_an_input_error():
    d = {"scene": {}}
    d["scene"]["again"] = d
    with pytest.raises(ps.InputError, match="nested deeper than 64 levels"):
        ps.Scenario.from_dict(d)
    deep = {}
    cur = deep
    for _ in range(20000):
        cur["a"] = {}
        cur = cur["a"]
    with pytest.raises(ps.InputError, match="nested deeper"):
        ps.Scenario.from_dict(deep)
    lst = []
    lst.append(lst)
    with pytest.raises(ps.InputError, match="nested deeper"):
        ps.Scenario.from_dict({"star": lst})


CALIBRATION = """
[calibrate]
title = "slow"
base = "builtin:hu2017"
replicates = 2

[calibrate.optimizer]
global = "direct_l"
global_evaluations = 400
local = "bobyqa"
local_evaluations = 400

[[calibrate.parameter]]
key = "psf.sigma_px"
min = 0.3
max = 0.6

[[calibrate.target]]
name = "0 deg before"
run = "centre_x"
value = 0.0419
rel_sigma = 0.05
"""


def test_ctrl_c_stops_a_calibration_with_keyboard_interrupt(tmp_path):
    # NLopt turns any exception of the objective into "nlopt failure": the
    # calibration rethrows the interrupt itself.
    code = r"""
import sys, time, pystarsim as ps
s = ps.Scenario.from_toml(open(sys.argv[1]).read())
t = None
try:
    print("started", flush=True)
    ps.run("calibrate", s, out=sys.argv[2], progress=False)
    print("finished")
except KeyboardInterrupt:
    print("interrupted %.6f" % time.time())
except Exception as e:
    print("raised %s: %s" % (type(e).__name__, e))
"""
    cal = tmp_path / "cal.toml"
    cal.write_text(CALIBRATION)
    out = tmp_path / "run"
    p = subprocess.Popen([sys.executable, "-c", code, str(cal), str(out)], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "started"
    time.sleep(3.0)
    t = time.time()
    p.send_signal(signal.SIGINT)
    stdout, _ = p.communicate(timeout=120)
    m = re.match(r"interrupted ([0-9.]+)$", stdout.strip())
    assert m, stdout
    latency = float(m.group(1)) - t
    assert latency < 0.5, latency  # 8-60 ms measured here
    assert not out.exists()
    assert not list(tmp_path.glob(".run*"))


def test_arrays_coordinates_and_seeds_are_checked_as_the_library_checks_them():
    import numpy as np
    c = ps.Centroider("cog")
    with pytest.raises(TypeError, match="complex"):
        c.centroid(np.ones((8, 8), dtype=complex))
    with pytest.raises(TypeError, match="array of numbers"):
        c.centroid(np.array([["a", "b"], ["c", "d"]]))
    with pytest.raises(ValueError, match="2\\^29"):
        ps.square_window(2**31 - 1, 0, 3)
    with pytest.raises(ValueError, match="2\\^28"):
        ps.square_window(0, 0, 2**30)
    psf = ps.Psf({"model": "gaussian", "sigma_px": 1.0})
    with pytest.raises(ValueError, match="2\\^30"):
        psf.pixels(0.0, 0.0, (4, 4), origin=(2**31 - 2, 0))
    scene = ps.Scene(ps.Scenario.default("render"))
    with pytest.raises(ps.InputError, match="0..9223372036854775807"):
        scene.render(seed=2**63)
    with pytest.raises(ps.InputError, match="0..9223372036854775807"):
        scene.render(seed=-1)
    with pytest.raises(TypeError, match="seed"):
        scene.render(seed=1.5)


def test_a_frame_too_large_for_memory_is_refused_before_it_is_allocated():
    big = ps.Scene(ps.Scenario.default("render").with_set({"camera.width_px": 60000, "camera.height_px": 60000}))
    with pytest.raises(ps.InputError, match="px frame needs about"):
        big.render()
    with pytest.raises(ps.InputError, match="px frame needs about"):
        big.expected_electrons()


SWEEP = """[sweep]
title = "long"
base = "builtin:hu2017"
runs = ["centre_x", "cal_x_uy0125"]
set = ["microstep.frames_per_position=120"]
replicates = 4

[[sweep.axis]]
key = "detector.fill_x"
linspace = [0.5, 1.0, 24]
"""


def test_ctrl_c_of_a_sweep_is_a_keyboard_interrupt_that_keeps_its_finished_tasks(tmp_path):
    # It used to crash (the nested micro-step loops were cancelled half done).
    code = r"""
import sys, pystarsim as ps
s = ps.Scenario.from_file(sys.argv[1])
print("started", flush=True)
try:
    ps.run("sweep", s, out=sys.argv[2], progress=False, resume=True)
    print("finished")
except KeyboardInterrupt:
    print("interrupted")
"""
    sweep = tmp_path / "s.toml"
    sweep.write_text(SWEEP)
    out = tmp_path / "run"
    for rep in range(3):
        p = subprocess.Popen([sys.executable, "-c", code, str(sweep), str(out)], stdout=subprocess.PIPE, text=True)
        assert p.stdout.readline().strip() == "started"
        time.sleep(1.5 + 0.5 * rep)
        p.send_signal(signal.SIGINT)
        stdout, _ = p.communicate(timeout=120)
        assert p.returncode == 0 and stdout.strip() == "interrupted", (p.returncode, stdout)
        assert not out.exists()
        hidden = sorted(x.name for x in tmp_path.glob(".run*"))
        assert hidden in ([], [".run.starsim-sweep"]), hidden  # only the checkpoints, by the rule
    r = ps.run("sweep", ps.Scenario.from_file(str(sweep)), out=out, resume=True, progress=False)
    assert (out / "results.csv").is_file() and r.out == str(out)
    assert not list(tmp_path.glob(".run*"))
