"""Hardening II (issue 23) on real processes.

  task_fault    a sweep whose checkpoint write fails (ulimit -f) while other
                tasks run nested micro-step loops exits 1 (never a crash), at
                several thread counts, repeated; its one line ends with the
                resume hint; no lock or staging folder is left; --resume then
                finishes it to the bytes of a fresh run
  inputs        no output replaces an input of its run, however spelled (a
                relative path, ./, a symlink, a hard link): --junit on the study
                or its baseline, compensate --out on the model or the table,
                --out on the folder that holds the scenario or a frame
  record        render/starmap/attitude record their --frames/--seed/--format/
                --attitudes in scenario.toml, and starsim-run.json holds the
                command line; the recorded scenario reproduces the folder
  names         output folder names up to 255 characters work; write errors
                name the run's path, never the hidden staging folder
  readers       lenient-reader cases: negative or inconsistent values refused
                with the file, line and key
  plots         under address-space limits from 150 to 400 MB a run with plots
                exits 0, or 1 with one line about the plots, never a signal
                (fontconfig used to crash); nothing is left behind. A renderer
                that dies mid-plot is one line naming its signal and its last
                message; one from another build is passed over

usage: hardening_checks.py STARSIM_CLI SOURCE_DIR WORK_DIR [TEST ...]
"""
import glob
import os
import resource
import shutil
import subprocess
import sys

from cli_common import check, run_named, tree_diff, write

CLI = SRC = WORK = None

SWEEP = """[sweep]
title = "fault"
base = "builtin:hu2017"
runs = ["centre_x", "cal_x_uy0125", "cal_x_uy0375"]
set = ["microstep.frames_per_position=4"]
replicates = 2

[[sweep.axis]]
key = "detector.fill_x"
linspace = [0.5, 1.0, 6]
"""


def run(args, cwd, fsize_kib=None, timeout=600, as_kib=None, env=None):
    def limit():
        if fsize_kib is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize_kib * 1024, fsize_kib * 1024))
        if as_kib is not None:
            resource.setrlimit(resource.RLIMIT_AS, (as_kib * 1024, as_kib * 1024))
    return subprocess.run([CLI] + [str(a) for a in args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, preexec_fn=limit, stdin=subprocess.DEVNULL,
                          env=None if env is None else {**os.environ, **env})


def one_error_line(r, what):
    lines = r.stderr.strip().splitlines()
    errors = [l for l in lines if not l.startswith("starsim: warning:")]
    check(len(errors) == 1 and errors[0].startswith("starsim: error: "), f"{what}: not one error line: {r.stderr!r}")
    return errors[-1] if errors else ""


def hidden(d, name):
    return sorted(os.path.basename(p) for p in glob.glob(os.path.join(d, "." + name + ".*")))


def test_task_fault():
    d = os.path.join(WORK, "task_fault")
    os.makedirs(d)
    write(os.path.join(d, "s.toml"), SWEEP)
    r = run(["sweep", "s.toml", "--out", "fresh", "-q"], d)
    check(r.returncode == 0, f"task_fault: the fault-free sweep failed: {r.stderr}")
    tried = survived = 0
    for threads in (1, 2, 4):
        for rep in range(4):
            out = f"out{threads}_{rep}"
            r = run(["sweep", "s.toml", "--out", out, "-q", "--threads", threads], d, fsize_kib=1)
            tried += 1
            ok = r.returncode == 1
            check(ok, f"task_fault: threads {threads} rep {rep}: exit {r.returncode} (a crash is < 0 or 139): {r.stderr}")
            line = one_error_line(r, f"task_fault {threads}/{rep}")
            check("--resume finishes the sweep" in line, f"task_fault: the last words do not say how to resume: {line}")
            check(not os.path.exists(os.path.join(d, out)), "task_fault: a result folder after a failure")
            left = [h for h in hidden(d, out) if not h.endswith(".starsim-sweep")]
            check(left == [], f"task_fault: left behind: {left}")
            survived += ok
    # The failed run resumes to the fresh run's bytes.
    r = run(["sweep", "s.toml", "--out", "out1_0", "-q"], d)
    check(r.returncode == 2 and "--resume" in r.stderr, f"task_fault: a plain rerun must ask for --resume: {r.stderr}")
    r = run(["sweep", "s.toml", "--out", "out1_0", "-q", "--resume"], d)
    check(r.returncode == 0, f"task_fault: --resume failed: {r.stderr}")
    dd = tree_diff(os.path.join(d, "out1_0"), os.path.join(d, "fresh"))
    check(dd == [], f"task_fault: the resumed folder differs from a fresh run in {dd}")
    print(f"task_fault: {survived} of {tried} faulted sweeps exited 1 with the resume hint; the resumed one equals a fresh run")


def test_inputs():
    d = os.path.join(WORK, "inputs")
    os.makedirs(d)
    tried = refused = 0

    def refuse(args, target, what):
        nonlocal tried, refused
        before = {}
        if os.path.isfile(target):
            with open(target, "rb") as f:
                before[target] = f.read()
        r = run(args, d)
        tried += 1
        line = one_error_line(r, what)
        ok = r.returncode == 2 and "input of this run" in line
        check(ok, f"inputs: {what}: exit {r.returncode}: {r.stderr!r}")
        for p, b in before.items():
            with open(p, "rb") as f:
                check(f.read() == b, f"inputs: {what}: {p} was changed")
        refused += ok

    # A copy of a regression study beside the sweeps it names (../sweeps/).
    shutil.copytree(os.path.join(SRC, "scenarios", "sweeps"), os.path.join(WORK, "sweeps"))
    study = os.path.join(SRC, "scenarios", "regress", "brightness.toml")
    shutil.copy(study, os.path.join(d, "study.toml"))
    shutil.copy(study.replace(".toml", ".baseline.toml"), os.path.join(d, "study.baseline.toml"))
    refuse(["regress", "study.toml", "--junit", "study.toml"], os.path.join(d, "study.toml"), "--junit on the study")
    refuse(["regress", "study.toml", "--junit", "./study.baseline.toml"], os.path.join(d, "study.baseline.toml"),
           "--junit on the baseline")
    os.symlink("study.toml", os.path.join(d, "link.toml"))
    refuse(["regress", "study.toml", "--junit", "link.toml"], os.path.join(d, "study.toml"), "--junit on a symlink")
    os.link(os.path.join(d, "study.toml"), os.path.join(d, "hard.toml"))
    refuse(["regress", "study.toml", "--junit", "hard.toml"], os.path.join(d, "study.toml"), "--junit on a hard link")

    r = run(["microstep", "--out", "ms", "-q"], d)
    check(r.returncode == 0, f"inputs: microstep failed: {r.stderr}")
    models = sorted(glob.glob(os.path.join(d, "ms", "models", "*.json")))
    check(models, "inputs: microstep wrote no model")
    write(os.path.join(d, "c.csv"), "x,y\n10.25,20.5\n")
    if models:
        m = os.path.relpath(models[0], d)
        refuse(["compensate", m, "c.csv", "--out", m], models[0], "compensate --out on the model")
        refuse(["compensate", m, "c.csv", "--out", "c.csv"], os.path.join(d, "c.csv"), "compensate --out on the table")
        r = run(["compensate", m, "c.csv", "--out", "corrected.csv"], d)
        check(r.returncode == 0, f"inputs: a plain compensate failed: {r.stderr}")

    r = run(["render", "--frames", "1", "--format", "fits", "--out", "r", "-q"], d)
    check(r.returncode == 0, f"inputs: render failed: {r.stderr}")
    refuse(["render", "r/scenario.toml", "--out", "r", "-q"], os.path.join(d, "r", "scenario.toml"),
           "--out holding the scenario")
    refuse(["render", "./r/../r/scenario.toml", "--out", "./r/", "-q"], os.path.join(d, "r", "scenario.toml"),
           "--out holding the scenario, spelled otherwise")
    refuse(["extract", "r/frame_0000.fits", "--out", "r", "-q"], os.path.join(d, "r", "frame_0000.fits"),
           "extract --out holding the frame")
    check(os.path.isfile(os.path.join(d, "r", "frame_0000.fits")), "inputs: the render folder lost its frame")
    print(f"inputs: {refused} of {tried} outputs naming an input refused, inputs unchanged")


def test_record():
    d = os.path.join(WORK, "record")
    os.makedirs(d)
    import json
    r = run(["render", "--frames", "1", "--seed", "77", "--format", "fits", "--out", "a", "-q"], d)
    check(r.returncode == 0, f"record: render failed: {r.stderr}")
    with open(os.path.join(d, "a", "scenario.toml")) as f:
        s = f.read()
    check("frames = 1" in s and "seed = 77" in s and "'fits'" in s.replace('"', "'"),
          "record: scenario.toml does not hold --frames 1 --seed 77 --format fits")
    with open(os.path.join(d, "a", "starsim-run.json")) as f:
        m = json.load(f)
    check(m.get("command_line") == ["starsim", "render", "--frames", "1", "--seed", "77", "--format", "fits"],
          f"record: command_line is {m.get('command_line')}")
    shutil.copy(os.path.join(d, "a", "scenario.toml"), os.path.join(d, "again.toml"))
    r = run(["render", "again.toml", "--out", "b", "-q"], d)
    check(r.returncode == 0, f"record: rerun failed: {r.stderr}")
    dd = [p for p in tree_diff(os.path.join(d, "a"), os.path.join(d, "b")) if p != "starsim-run.json"]
    check(dd == [], f"record: the recorded scenario does not reproduce the folder: {dd}")
    r = run(["starmap", "--seed", "5", "--frames", "2", "--random", "--format", "fits", "--out", "sm", "-q"], d)
    check(r.returncode == 0, f"record: starmap failed: {r.stderr}")
    with open(os.path.join(d, "sm", "scenario.toml")) as f:
        s = f.read()
    check("frames = 2" in s and "seed = 5" in s and "random = true" in s, "record: starmap's scenario.toml lacks its options")
    r = run(["attitude", "--attitudes", "3", "--seed", "9", "--out", "att", "-q"], d)
    check(r.returncode == 0, f"record: attitude failed: {r.stderr}")
    with open(os.path.join(d, "att", "scenario.toml")) as f:
        s = f.read()
    check("attitudes = 3" in s and "seed = 9" in s, "record: attitude's scenario.toml lacks its options")
    # Options that cannot change a result are not recorded: folders stay identical.
    r = run(["render", "--frames", "1", "--seed", "77", "--format", "fits", "--out", "c", "-q", "--threads", "1"], d)
    dd = tree_diff(os.path.join(d, "a"), os.path.join(d, "c"))
    check(r.returncode == 0 and dd == [], f"record: --threads/--out changed the folder: {dd}")
    print("record: options recorded in scenario.toml, the command line in starsim-run.json; the record reproduces the run")


def test_names():
    d = os.path.join(WORK, "names")
    os.makedirs(d)
    for n in (200, 233, 240, 255):
        name = "n" * n
        r = run(["render", "--frames", "1", "--format", "fits", "--out", name, "-q"], d)
        check(r.returncode == 0 and os.path.isfile(os.path.join(d, name, "frame_0000.fits")),
              f"names: a {n}-character folder name fails: {r.stderr}")
        r = run(["render", "--frames", "1", "--format", "fits", "--out", name, "-q"], d)
        check(r.returncode == 0, f"names: rerun into a {n}-character folder fails: {r.stderr}")
        shutil.rmtree(os.path.join(d, name))
    check([p for p in os.listdir(d) if p.startswith(".")] == [], f"names: hidden files left: {os.listdir(d)}")
    r = run(["render", "--frames", "1", "--format", "fits", "--out", "small", "-q"], d, fsize_kib=4)
    line = one_error_line(r, "names: write error")
    check(r.returncode == 1 and "small/frame_0000.fits" in line and "staging" not in line,
          f"names: the write error does not name the run's path: {line}")
    print("names: folder names of 200-255 characters work; write errors name the run's path")


def test_readers():
    d = os.path.join(WORK, "readers")
    os.makedirs(d)
    r = run(["microstep", "--out", "ms", "-q"], d)
    models = sorted(glob.glob(os.path.join(d, "ms", "models", "*.json")))
    tried = refused = 0
    cases = []
    if models:
        m = os.path.relpath(models[0], d)
        write(os.path.join(d, "far.csv"), "x,y\n1e308,2\n")
        cases.append((["compensate", m, "far.csv"], "far.csv:2", "a centroid at x = 1e308"))
    write(os.path.join(d, "f.csv"), "x,y\n1,2\n")
    r = run(["render", "--frames", "1", "--format", "fits", "--out", "r", "-q"], d)
    cases.append((["extract", "r/frame_0000.fits", "--saturation", "-1", "--out", "x"], "--saturation", "negative saturation"))
    cases.append((["extract", "r/frame_0000.fits", "--gain", "-5", "--out", "x"], "--gain", "negative gain"))
    os.makedirs(os.path.join(d, "afolder.fits"))
    cases.append((["extract", "afolder.fits", "--out", "x"], "afolder.fits", "a folder as a frame"))
    os.mkfifo(os.path.join(d, "fifo.fits"))
    cases.append((["extract", "fifo.fits", "--out", "x"], "fifo.fits", "a FIFO as a frame"))
    # Damaged PNGs: one line (libpng used to print its own "libpng error:" line too).
    r = run(["render", "--frames", "1", "--format", "png", "--out", "rp", "-q"], d)
    with open(os.path.join(d, "rp", "frame_0000.png"), "rb") as f:
        png = bytearray(f.read())
    with open(os.path.join(d, "truncated.png"), "wb") as f:
        f.write(png[: len(png) // 2])
    png[len(png) // 3] ^= 0xFF
    with open(os.path.join(d, "damaged.png"), "wb") as f:
        f.write(png)
    cases.append((["extract", "truncated.png", "--out", "x"], "truncated.png", "a truncated PNG"))
    cases.append((["extract", "damaged.png", "--out", "x"], "damaged.png", "a PNG with a damaged byte"))
    # A FITS frame with a negative GAIN: named, not dropped as "no gain".
    r = run(["render", "--frames", "1", "--format", "fits", "--out", "rf", "-q"], d)
    with open(os.path.join(d, "rf", "frame_0000.fits"), "rb") as f:
        fits = bytearray(f.read())
    i = fits.find(b"GAIN    =")
    if i >= 0:
        fits[i:i + 80] = b"GAIN    =                 -5.0 / e-/ADU".ljust(80)
        with open(os.path.join(d, "gain.fits"), "wb") as f:
            f.write(fits)
        cases.append((["extract", "gain.fits", "--out", "x"], "'GAIN'", "a FITS GAIN of -5"))
    check(i >= 0, "readers: the rendered FITS has no GAIN card")
    for args, named, what in cases:
        r = run(args, d)
        tried += 1
        line = one_error_line(r, what)
        ok = r.returncode == 2 and named in line
        check(ok, f"readers: {what}: exit {r.returncode}: {r.stderr!r}")
        check(not os.path.exists(os.path.join(d, "x")), f"readers: {what}: wrote output")
        shutil.rmtree(os.path.join(d, "x"), ignore_errors=True)
        refused += ok
    print(f"readers: {refused} of {tried} lenient-reader cases refused with file and key")


def test_plots():
    d = os.path.join(WORK, "plots")
    os.makedirs(d)
    tried = clean = 0
    for v in range(150000, 400001, 25000):
        for rep in range(2):
            r = run(["microstep", "--out", "m", "-q"], d, as_kib=v)
            tried += 1
            ok = r.returncode == 0 or (r.returncode in (1, 2) and len(r.stderr.strip().splitlines()) == 1)
            check(ok, f"plots: ulimit -v {v}: exit {r.returncode}: {r.stderr[-300:]!r}")
            left = [p for p in os.listdir(d) if p.startswith(".")]
            check(left == [], f"plots: ulimit -v {v}: left {left}")
            clean += ok
            shutil.rmtree(os.path.join(d, "m"), ignore_errors=True)
    print(f"plots: {clean} of {tried} runs under address-space limits ended with exit 0 or one error line")
    # Renderers standing in for starsim-svg (STARSIM_SVG_RENDERER is tried first).
    version = subprocess.run([CLI, "--version"], capture_output=True, text=True).stdout.split()[-1]
    hello = f"starsim-svg 2 {version}"
    dying, other = os.path.join(d, "dying.sh"), os.path.join(d, "other.sh")
    write(dying, f"#!/bin/sh\nprintf '{hello}\\n'\necho 'renderer: out of luck' >&2\n"
                  "kill -SEGV $$\n")
    write(other, "#!/bin/sh\nprintf 'starsim-svg 2 0.0.0-other\\n'\ncat >/dev/null\n")
    for f in (dying, other):
        os.chmod(f, 0o755)
    r = run(["microstep", "--out", "m", "-q"], d, env={"STARSIM_SVG_RENDERER": dying})
    line = one_error_line(r, "plots: a dying renderer")
    check(r.returncode == 1 and "signal 11" in line and "renderer: out of luck" in line,
          f"plots: a dying renderer: exit {r.returncode}: {r.stderr!r}")
    check(not os.path.exists(os.path.join(d, "m")) and hidden(d, "m") == [],
          "plots: a dying renderer left output")
    r = run(["microstep", "--out", "m", "-q"], d, env={"STARSIM_SVG_RENDERER": other})
    check(r.returncode == 0 and os.path.exists(os.path.join(d, "m", "plots", "table1_centre_edge.png")),
          f"plots: a renderer of another build was not passed over: exit {r.returncode}: {r.stderr!r}")
    print("plots: a dying renderer is one error line; one from another build is passed over")


TESTS = {"task_fault": test_task_fault, "inputs": test_inputs, "record": test_record, "names": test_names,
         "readers": test_readers, "plots": test_plots}


def main():
    global CLI, SRC, WORK
    CLI, SRC, WORK = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2]), os.path.abspath(sys.argv[3])
    return run_named(TESTS, WORK, sys.argv[4:])


if __name__ == "__main__":
    sys.exit(main())
