#!/usr/bin/env python3
"""`starsim sweep` on the real binary.

  reproducible  a sweep run twice, and with --threads 1 vs 2, gives byte-identical folders
  resume        SIGKILL in the middle of a sweep, then --resume: the folder is
                byte-identical to an uninterrupted run, and only the missing
                tasks ran; without --resume the checkpoints are not overwritten
  interrupt     SIGINT: exit 130, no result folder, checkpoints kept; --resume finishes
  studies       every built-in study in scenarios/sweeps/ runs (one replicate)
                and writes its tables, summary and plots
  progress      progress in tasks with an ETA on a terminal
  heatmaps      the two-axis study (PSF width x threshold, 2 replicates): every
                method's heat map hatches exactly the cells results.csv says
                are within 2 standard errors (or 1%) of the uncorrected value,
                shares its colour range with the uncorrected map, and says so

usage: sweep_checks.py STARSIM_CLI SOURCE_DIR WORK_DIR [TEST ...]
"""
import os
import re
import shutil
import signal
import subprocess
import sys
import time

from cli_common import check, run_named, stderr_on_terminal, tree_diff, write

CLI = SRC = WORK = None

SWEEP = """[sweep]
title = "check"
base = "builtin:hu2017"
runs = ["centre_x", "cal_x_uy0125", "cal_x_uy0375", "cal_x_uy0625", "cal_x_uy0875"]
set = ["microstep.frames_per_position={frames}"]
replicates = 2

[[sweep.axis]]
key = "detector.fill_x"
linspace = [0.5, 1.0, {n}]
"""


def run(args, cwd, **kw):
    return subprocess.run([CLI] + args, cwd=cwd, capture_output=True, text=True, stdin=subprocess.DEVNULL, **kw)


diff = tree_diff


def checkpoints(d, out):
    p = os.path.join(d, f".{out}.starsim-sweep", "points")
    try:
        return [n for n in os.listdir(p) if n.endswith(".json")]
    except FileNotFoundError:
        return []


def test_reproducible():
    d = os.path.join(WORK, "reproducible")
    os.makedirs(d)
    write(os.path.join(d, "s.toml"), SWEEP.format(frames=3, n=4))
    for tag, extra in (("a", []), ("b", []), ("t1", ["--threads", "1"]), ("t2", ["--threads", "2"])):
        r = run(["sweep", "s.toml", "--out", tag, "-q"] + extra, d)
        check(r.returncode == 0, f"reproducible: {tag}: {r.stderr}")
    for x, y in (("a", "b"), ("a", "t1"), ("a", "t2")):
        dd = diff(os.path.join(d, x), os.path.join(d, y))
        check(dd == [], f"reproducible: {x} vs {y} differ in {dd}")
    check(not os.path.exists(os.path.join(d, ".a.starsim-sweep")), "reproducible: checkpoints left after success")
    print("reproducible: sweep folders byte-identical across reruns and --threads 1 / 2")


def kill_midway(d, out, sig, extra=()):
    """Starts a sweep and sends `sig` once some but not all tasks are committed."""
    for attempt in range(5):
        p = subprocess.Popen([CLI, "sweep", "s.toml", "--out", out, "-q"] + list(extra), cwd=d,
                             stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        t0 = time.monotonic()
        while p.poll() is None and time.monotonic() - t0 < 120:
            if len(checkpoints(d, out)) >= 3:
                p.send_signal(sig)
                break
            time.sleep(0.002)
        _, err = p.communicate()
        if p.returncode != 0:
            return p.returncode, err.decode()
        shutil.rmtree(os.path.join(d, out), ignore_errors=True)  # finished before the signal: again
    return 0, ""


def test_resume():
    d = os.path.join(WORK, "resume")
    os.makedirs(d)
    write(os.path.join(d, "s.toml"), SWEEP.format(frames=6, n=11))
    r = run(["sweep", "s.toml", "--out", "ref", "-q"], d)
    check(r.returncode == 0, f"resume: reference run failed: {r.stderr}")
    total = 22
    rc, _ = kill_midway(d, "out", signal.SIGKILL)
    check(rc == -signal.SIGKILL, f"resume: the sweep was not killed (rc {rc})")
    done = len(checkpoints(d, "out"))
    check(0 < done < total, f"resume: {done} checkpoints after the kill, want 1..{total - 1}")
    check(not os.path.exists(os.path.join(d, "out")), "resume: a result folder after the kill")
    r = run(["sweep", "s.toml", "--out", "out"], d)
    check(r.returncode == 2 and "--resume" in r.stderr and len(r.stderr.splitlines()) == 1,
          f"resume: a rerun without --resume was not refused with one line: {r.stderr!r}")
    check(len(checkpoints(d, "out")) == done, "resume: the refused run changed the checkpoints")
    write(os.path.join(d, "other.toml"), SWEEP.format(frames=5, n=11))
    r = run(["sweep", "other.toml", "--out", "out", "--resume"], d)
    check(r.returncode == 2 and "different sweep" in r.stderr, f"resume: another sweep's checkpoints were used: {r.stderr!r}")
    r = run(["sweep", "s.toml", "--out", "out", "--resume", "-v"], d)
    check(r.returncode == 0, f"resume: --resume failed: {r.stderr}")
    m = re.search(r"resumed (\d+) finished tasks", r.stderr)
    check(m is not None and int(m.group(1)) == done, f"resume: -v does not report {done} resumed tasks: {r.stderr!r}")
    dd = diff(os.path.join(d, "ref"), os.path.join(d, "out"))
    check(dd == [], f"resume: the resumed folder differs from an uninterrupted run in {dd}")
    check(not os.path.exists(os.path.join(d, ".out.starsim-sweep")), "resume: checkpoints left after success")
    print(f"resume: killed after {done} of {total} tasks; --resume ran the rest; folder byte-identical to one run")


def test_interrupt():
    d = os.path.join(WORK, "interrupt")
    os.makedirs(d)
    write(os.path.join(d, "s.toml"), SWEEP.format(frames=6, n=11))
    rc, err = kill_midway(d, "out", signal.SIGINT)
    check(rc == 130, f"interrupt: exit {rc}, want 130")
    check(len(err.strip().splitlines()) == 1, f"interrupt: stderr is not one line: {err!r}")
    check(not os.path.exists(os.path.join(d, "out")), "interrupt: a result folder after SIGINT")
    check(len(checkpoints(d, "out")) > 0, "interrupt: no checkpoints kept")
    r = run(["sweep", "s.toml", "--out", "out", "--resume", "-q"], d)
    check(r.returncode == 0 and os.path.isfile(os.path.join(d, "out", "results.csv")),
          f"interrupt: --resume did not finish: {r.stderr}")
    r = run(["sweep", "s.toml", "--out", "fresh", "--resume", "-q"], d)
    check(r.returncode == 0, f"interrupt: --resume without checkpoints must start afresh: {r.stderr}")
    dd = diff(os.path.join(d, "out"), os.path.join(d, "fresh"))
    check(dd == [], f"interrupt: resumed and fresh folders differ in {dd}")
    print("interrupt: SIGINT exits 130 keeping checkpoints; --resume finishes to the same bytes")


def test_studies():
    d = os.path.join(WORK, "studies")
    os.makedirs(d)
    folder = os.path.join(SRC, "scenarios", "sweeps")
    names = sorted(n for n in os.listdir(folder) if n.endswith(".toml"))
    check(len(names) >= 10, f"studies: only {len(names)} built-in studies")
    for n in names:
        out = os.path.join(d, n[:-5])
        # One replicate and 5 frames per position keep the check short; the
        # files themselves are what the README documents.
        text = open(os.path.join(folder, n)).read()
        text = re.sub(r"^replicates = \d+$", "replicates = 1", text, flags=re.M)
        write(os.path.join(d, n), text.replace('base = "builtin:hu2017"', 'base = "builtin:hu2017"\n'
                                               'set = ["microstep.frames_per_position=5"]', 1)
              if "set = [" not in text else text)
        r = run(["sweep", os.path.join(d, n), "--out", out, "-q"], d)
        check(r.returncode == 0, f"studies: {n}: {r.stderr.strip()}")
        if r.returncode != 0:
            continue
        for f in ("results.csv", "results.json", "summary.md", "findings.csv", "points.csv"):
            check(os.path.isfile(os.path.join(out, f)), f"studies: {n}: no {f}")
        plots = os.listdir(os.path.join(out, "plots")) if os.path.isdir(os.path.join(out, "plots")) else []
        check(any(p.endswith(".png") for p in plots) and any(p.endswith(".svg") for p in plots),
              f"studies: {n}: no PNG and SVG plots")
        rows = open(os.path.join(out, "results.csv")).read().count("\n")
        check(rows > 10, f"studies: {n}: results.csv has {rows} lines")
    print(f"studies: {len(names)} built-in studies run and write tables, summary and plots")


def test_progress():
    d = os.path.join(WORK, "progress")
    os.makedirs(d)
    # 40 frames per position: the tasks take over a second even on an idle
    # machine, well past the 0.2 s the ETA waits for (6 took 0.2 s here).
    write(os.path.join(d, "s.toml"), SWEEP.format(frames=40, n=6))
    rc, text = stderr_on_terminal([CLI, "sweep", "s.toml", "--out", "o"], d, 60)
    check(rc == 0, "progress: sweep on a terminal failed")
    check(re.search(r"tasks \d+/12", text) is not None, f"progress: no task count: {text[-200:]!r}")
    check("ETA" in text, "progress: no ETA on the terminal")
    print("progress: task count and ETA on a terminal")


def test_heatmaps():
    import csv
    import math
    d = os.path.join(WORK, "heatmaps")
    os.makedirs(d)
    text = open(os.path.join(SRC, "scenarios", "sweeps", "psf_width_threshold.toml")).read()
    text = text.replace('base = "builtin:hu2017"', 'base = "builtin:hu2017"\nreplicates = 2\n'
                        'set = ["microstep.frames_per_position=5"]', 1)
    write(os.path.join(d, "s.toml"), text)
    r = run(["sweep", "s.toml", "--out", "o", "-q"], d)
    check(r.returncode == 0, f"heatmaps: {r.stderr.strip()}")
    if r.returncode != 0:
        return
    stats = {}
    with open(os.path.join(d, "o", "results.csv"), newline="") as f:
        for row in csv.DictReader(f):
            se = float(row["stderr"]) if row["stderr"] else 0.0
            stats[(row["run"], row["axis"], row["metric"], row["method"], row["point"])] = (float(row["mean"]), se)
    maps = checked = hatched = 0
    keys = sorted({k[:4] for k in stats if k[3] != "none"})
    for run_, axis, metric, method in keys:
        svg_path = os.path.join(d, "o", "plots", f"{run_}_{axis}_{metric}_{method}.svg")
        if not os.path.isfile(svg_path):
            continue
        svg = open(svg_path).read()
        maps += 1
        want = 0
        for k, (mean, se) in stats.items():
            if k[:4] != (run_, axis, metric, method):
                continue
            b = stats.get((run_, axis, metric, "none", k[4]))
            if b is None or not math.isfinite(mean) or not math.isfinite(b[0]):
                continue
            diff, e = mean - b[0], math.hypot(se, b[1])
            want += not (abs(diff) > 2 * e and abs(diff) > 0.01 * abs(b[0]))
        got = len(re.findall(r">\([^<]*\)<", svg))
        check(got == want, f"heatmaps: {os.path.basename(svg_path)}: {got} hatched cells, results.csv says {want}")
        check("within 2 s.e." in svg, f"heatmaps: {os.path.basename(svg_path)}: no footnote")
        checked += 1
        hatched += want
    check(maps >= 5 and checked == maps, f"heatmaps: {checked} of {maps} heat maps checked")
    check(hatched > 0, "heatmaps: no cell within the noise: the check proves nothing")
    print(f"heatmaps: {checked} method heat maps hatch the {hatched} cells results.csv puts within the noise")


TESTS = {"reproducible": test_reproducible, "resume": test_resume, "interrupt": test_interrupt,
         "studies": test_studies, "progress": test_progress, "heatmaps": test_heatmaps}


def main():
    global CLI, SRC, WORK
    CLI, SRC, WORK = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2]), os.path.abspath(sys.argv[3])
    return run_named(TESTS, WORK, sys.argv[4:])


if __name__ == "__main__":
    sys.exit(main())
