"""How pystarsim runs: the GIL released during C++ work, TBB with spawned
processes, Ctrl-C, thread counts, and the README's example."""
import multiprocessing
import os
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import pystarsim as ps
from conftest import folder_files

BIG = ps.Scenario.default().with_set({"camera.width_px": 2048, "camera.height_px": 2048})


def ticks_while(target):
    """Runs target in a thread; the times at which this thread's pure-Python loop ticked meanwhile."""
    t = threading.Thread(target=target)
    ticks = []
    t.start()
    while t.is_alive():
        ticks.append(time.perf_counter())  # each tick needs the GIL
    t.join()
    return np.array(ticks)


def test_the_gil_is_released_while_cpp_renders():
    # A Python loop keeps its pace while another thread is inside long C++
    # calls. Were the GIL held, it would tick only at the calls' edges and
    # when the interpreter hands the GIL over between bytecodes (a C call that
    # holds it, such as sorting a list of 2e6 floats, lets 0.3% of the ticks through).
    scene = ps.Scene(BIG)
    rate = len(ticks_while(lambda: time.sleep(0.3))) / 0.3  # the loop's pace beside a sleeping thread
    calls = []

    def work():
        for f in range(6):
            t0 = time.perf_counter()
            scene.render(frame=f, threads=1)
            calls.append((t0, time.perf_counter()))

    ticks = ticks_while(work)
    inside = sum(int(((ticks > a) & (ticks < b)).sum()) for a, b in calls)
    busy = sum(b - a for a, b in calls)
    # about 100% here (0.4% for a C call holding the GIL); a loaded 2-core machine shares the core: >= 10%
    assert inside > 0.1 * rate * busy, (inside, rate * busy)


def _render_in_child(args):
    import pystarsim
    frame, seed = args
    return pystarsim.Scene(pystarsim.Scenario.default()).render(frame=frame, seed=seed)


@pytest.mark.parametrize("method", ["spawn", "forkserver"])
def test_spawned_processes_render_the_same_frames(method):
    ps.Scene(ps.Scenario.default()).render()  # TBB's pool is running in this process
    ctx = multiprocessing.get_context(method)
    with ctx.Pool(2) as pool:
        frames = pool.map(_render_in_child, [(f, 3) for f in range(4)])
    scene = ps.Scene(ps.Scenario.default())
    for f in range(4):
        assert np.array_equal(frames[f], scene.render(frame=f, seed=3))


def test_the_thread_count_does_not_change_a_runs_folder(tmp_path):
    ps.run("microstep", out=tmp_path / "one", threads=1)
    ps.run("microstep", out=tmp_path / "two", threads=2)
    assert folder_files(tmp_path / "one") == folder_files(tmp_path / "two")
    with pytest.raises(ValueError, match="threads"):
        ps.run("microstep", threads=-1)


def test_ctrl_c_stops_a_run_and_removes_its_partial_output(tmp_path):
    # A child process runs a long micro-step study (minutes); SIGINT stops it
    # with KeyboardInterrupt within seconds, and no folder is left.
    code = r"""
import sys, time, pystarsim as ps
long = ps.Scenario.default("microstep").with_set({"microstep.frames_per_position": 2000})
t = time.perf_counter()
try:
    ps.run("microstep", long, out=sys.argv[1], progress=False)
except KeyboardInterrupt:
    print("interrupted after %.1f s" % (time.perf_counter() - t))
"""
    out = tmp_path / "run"
    p = subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE, text=True)
    time.sleep(2.0)
    p.send_signal(signal.SIGINT)
    stdout, _ = p.communicate(timeout=120)
    m = re.match(r"interrupted after ([0-9.]+) s", stdout.strip())
    assert m and float(m.group(1)) < 20, stdout
    assert not out.exists()
    assert not list(tmp_path.glob(".*"))  # no staging folder either


def test_the_readmes_example_is_the_script_and_it_runs(tmp_path, source_dir):
    script = (source_dir / "python/examples/compensation.py").read_text()
    readme = (source_dir / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, re.S)
    assert script in blocks, "README's Python example differs from python/examples/compensation.py"
    png = tmp_path / "comp.png"
    p = subprocess.run([sys.executable, str(source_dir / "python/examples/compensation.py"), str(png)],
                       capture_output=True, text=True, env=dict(os.environ, MPLBACKEND="Agg"))
    assert p.returncode == 0, p.stderr
    before, after = map(float, re.search(r"RMS ([0-9.]+) px before, ([0-9.]+) px after", p.stdout).groups())
    assert after < 0.3 * before  # the compensation works on an independent run
    assert png.stat().st_size > 10000


def test_long_runs_show_progress_with_an_eta_on_a_terminal_only(tmp_path):
    import pty
    code = r"""
import pystarsim as ps
ps.run("microstep", ps.Scenario.default("microstep").with_set({"microstep.frames_per_position": 100}))  # a few seconds
"""
    # stderr a pseudo-terminal: progress lines with a rate and an ETA
    master, slave = pty.openpty()
    p = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                         stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    p.wait(timeout=300)
    os.close(master)
    tty = b"".join(chunks).decode(errors="replace")
    assert p.returncode == 0
    assert "pystarsim microstep: " in tty and "ETA" in tty, tty[-500:]
    # stderr a pipe: nothing
    q = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert q.returncode == 0 and q.stderr == ""
