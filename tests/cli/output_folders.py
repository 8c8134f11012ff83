#!/usr/bin/env python3
"""Output-folder guarantees of the starsim CLI, tested on the real binary.

  kill        SIGKILL at random moments of 20 renders into one folder: every
              time the folder holds exactly one complete run (old or new), and
              the next run leaves no stale staging folder or lock behind
  lock        a second run into a folder in use exits 2 ("in use")
  signals     SIGINT / SIGTERM: exit 130 / 143, one line, no partial output
  reproducible  two identical runs, and --threads 1 vs 2, give byte-identical folders
  progress    progress with an ETA on a terminal, silent when piped; -q
  write-error a file-size limit: exit 1 naming the file, nothing left
  force       a foreign non-empty folder is refused, --force replaces it

usage: output_folders.py STARSIM_CLI WORK_DIR [TEST ...]
"""
import os
import random
import re
import resource
import signal
import subprocess
import sys
import time

from cli_common import check, run_named, stderr_on_terminal, tree_diff, write

CLI = None
WORK = None

RENDER = """[scene]
exposure_s = 0.1
frames = {frames}
seed = {seed}
[camera]
width_px = 256
height_px = 256
pixel_pitch_um = 5.5
focal_length_mm = 25.0
[psf]
sigma_px = 0.9
[detector]
read_noise_e = 5.0
background_e_per_px_s = 100.0
adc_bits = 12
full_well_e = 20000.0
gain_e_per_dn = 4.0
prnu_rms = 0.01
[[star]]
x_px = 100.3
y_px = 80.7
electrons = 50000.0
[[star]]
x_px = 30.0
y_px = 200.2
electrons = 3000.0
"""

MICROSTEP = """[scene]
exposure_s = 0.1
seed = 11
[camera]
width_px = 2048
height_px = 2048
fov_x_deg = 18.0
[psf]
sigma_px = 0.4
[detector]
fill_x = 0.75
placement = "insensitive_left"
read_noise_e = 30.0
full_well_e = 20000.0
gain_e_per_dn = 40.0
bias_dn = 8.0
adc_bits = 8
[microstep]
electrons = 40000.0
positions = 40
frames_per_position = 4
[[microstep.run]]
name = "cal"
role = "calibration"
[[microstep.run]]
name = "edge"
tilt_deg = 8.0
[centroid]
threshold_dn = 120.0
[compensation]
order = 5
"""



def run(args, cwd, **kw):
    return subprocess.run([CLI] + args, cwd=cwd, capture_output=True, text=True, stdin=subprocess.DEVNULL, **kw)


def fits_seed(path):
    """SEED keyword of a FITS file (header parsed by hand: no astropy needed)."""
    with open(path, "rb") as f:
        head = f.read(2880 * 4)
    for i in range(0, len(head), 80):
        card = head[i:i + 80].decode("ascii", "replace")
        if card.startswith("SEED    ="):
            return int(card[10:30])
        if card.startswith("END "):
            break
    return None


def complete_run(folder):
    """(True, seed) if `folder` holds exactly one complete render run, else (False, reason)."""
    import json
    if not os.path.isdir(folder):
        return False, "no folder"
    try:
        with open(os.path.join(folder, "starsim-run.json")) as f:
            manifest = json.load(f)
    except Exception as e:  # noqa: BLE001
        return False, f"manifest: {e}"
    listed = {e["path"]: e["bytes"] for e in manifest["files"]}
    present = {}
    for root, _, names in os.walk(folder):
        for n in names:
            p = os.path.join(root, n)
            present[os.path.relpath(p, folder)] = os.path.getsize(p)
    present.pop("starsim-run.json")
    if present != listed:
        return False, f"files differ from the manifest: {sorted(set(present) ^ set(listed))[:5]}"
    with open(os.path.join(folder, "truth.csv")) as f:
        rows = f.read().splitlines()[1:]
    frames = {int(r.split(",")[0]) for r in rows}
    fits = sorted(n for n in present if n.endswith(".fits"))
    if len(fits) != len(frames):
        return False, f"{len(fits)} FITS frames, truth has {len(frames)}"
    seeds = {fits_seed(os.path.join(folder, n)) for n in fits}
    if len(seeds) != 1:
        return False, f"frames of several runs: seeds {seeds}"
    return True, seeds.pop()


def siblings(folder):
    """Hidden siblings (staging folders, locks) of an output folder."""
    parent, name = os.path.split(folder)
    return sorted(n for n in os.listdir(parent) if n.startswith("." + name + "."))


def wait_for_staging(folder, proc, timeout=20.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if any(".starsim-staging-" in n for n in siblings(folder)):
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.005)
    return False


def test_kill():
    d = os.path.join(WORK, "kill")
    os.makedirs(d)
    out = os.path.join(d, "out")
    scen = {}
    for seed, frames in ((101, 24), (202, 9)):  # different frame counts: a mix would show
        scen[seed] = os.path.join(d, f"s{seed}.toml")
        write(scen[seed], RENDER.format(frames=frames, seed=seed))
    t0 = time.monotonic()
    r = run(["render", scen[101], "--out", out, "-q"], d)
    duration = time.monotonic() - t0
    check(r.returncode == 0, f"kill: first render failed: {r.stderr}")
    rng = random.Random(20170717)
    current, survived = 101, 0
    for i in range(20):
        seed = 202 if current == 101 else 101
        p = subprocess.Popen([CLI, "render", scen[seed], "--out", out, "-q"], cwd=d,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.0, 1.2 * duration))
        p.send_signal(signal.SIGKILL)
        p.wait()
        ok, what = complete_run(out)
        check(ok, f"kill {i}: folder is not one complete run: {what}")
        if ok:
            check(what in (current, seed), f"kill {i}: seed {what} is neither the old nor the new run")
            if what == seed:
                current = seed
            else:
                survived += 1
    # The next run removes whatever a killed run left (staging folder, lock file).
    r = run(["render", scen[101], "--out", out, "-q"], d)
    check(r.returncode == 0, f"kill: run after the kills failed: {r.stderr}")
    check(complete_run(out) == (True, 101), "kill: final run incomplete")
    check(siblings(out) == [], f"kill: leftovers next to the folder: {siblings(out)}")
    print(f"kill: 20 SIGKILLs at random moments of a {duration:.2f} s render: the folder always held one complete "
          f"run ({survived} old, {20 - survived} new)")


def test_lock():
    d = os.path.join(WORK, "lock")
    os.makedirs(d)
    out = os.path.join(d, "out")
    s = os.path.join(d, "s.toml")
    long = os.path.join(d, "long.toml")
    write(s, RENDER.format(frames=2, seed=5))
    write(long, RENDER.format(frames=100000, seed=8))
    r = run(["render", s, "--out", out, "-q"], d)
    check(r.returncode == 0, f"lock: first render failed: {r.stderr}")
    refused = 0
    for trial in range(11):
        # A long run holds the folder; a second run into it must be refused at once.
        a = subprocess.Popen([CLI, "render", long, "--out", out, "-q"], cwd=d, stderr=subprocess.PIPE, text=True)
        if not wait_for_staging(out, a):
            check(False, f"lock {trial}: the long run never started staging")
            a.kill()
            a.wait()
            continue
        b = run(["render", s, "--out", out, "-q", "--seed", "6"], d)
        check(b.returncode == 2 and "in use" in b.stderr and len(b.stderr.splitlines()) == 1,
              f"lock {trial}: second run: exit {b.returncode}: {b.stderr.strip()}")
        refused += b.returncode == 2
        a.send_signal(signal.SIGTERM)
        a.communicate(timeout=20)
        check(a.returncode == 143, f"lock {trial}: the long run did not stop on SIGTERM: {a.returncode}")
        check(complete_run(out) == (True, 5), f"lock {trial}: folder is not the first run: {complete_run(out)}")
        check(siblings(out) == [], f"lock {trial}: leftovers: {siblings(out)}")
    print(f"lock: {refused}/11 second runs into a folder in use refused with 'in use'; the folder kept its run")


def test_signals():
    d = os.path.join(WORK, "signals")
    os.makedirs(d)
    out = os.path.join(d, "out")
    s = os.path.join(d, "s.toml")
    write(s, RENDER.format(frames=200, seed=9))
    rng = random.Random(7)
    trials = 0
    for sig, code in ((signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)):
        for trial in range(6):  # at random moments of the first frames, while files are being written
            p = subprocess.Popen([CLI, "render", s, "--out", out], cwd=d, stderr=subprocess.PIPE,
                                 stdout=subprocess.DEVNULL, text=True)
            check(wait_for_staging(out, p), f"signals: {sig.name}: run never started staging")
            time.sleep(rng.uniform(0.0, 0.3))
            p.send_signal(sig)
            err = p.communicate(timeout=20)[1]
            check(p.returncode == code, f"signals: {sig.name} {trial}: exit {p.returncode}, want {code}")
            lines = [l for l in err.splitlines() if l.strip()]
            check(len(lines) == 1 and "interrupted" in lines[0], f"signals: {sig.name} {trial}: stderr {err!r}")
            check(not os.path.exists(out), f"signals: {sig.name} {trial}: the output folder exists")
            check(siblings(out) == [], f"signals: {sig.name} {trial}: leftovers: {siblings(out)}")
            trials += 1
    print(f"signals: {trials} SIGINT/SIGTERM/SIGHUP at random moments: exit 130/143/129 with one line, "
          "no partial output, no staging or lock left")


same_tree = tree_diff


def test_reproducible():
    d = os.path.join(WORK, "reproducible")
    os.makedirs(d)
    s = os.path.join(d, "s.toml")
    write(s, RENDER.format(frames=3, seed=77))
    m = os.path.join(d, "m.toml")
    write(m, MICROSTEP)
    counted = 0
    for cmd, scenario in (("render", s), ("microstep", m)):
        outs = []
        for tag, threads in (("a", "2"), ("b", "2"), ("t1", "1"), ("t2", "2")):
            time.sleep(1.1)  # a clock time inside any file would differ between the runs
            o = os.path.join(d, f"{cmd}-{tag}")
            r = run([cmd, scenario, "--out", o, "--threads", threads, "-q"], d)
            check(r.returncode == 0, f"reproducible: {cmd} {tag}: {r.stderr}")
            outs.append(o)
        for x, y in ((outs[0], outs[1]), (outs[2], outs[3])):
            diff = same_tree(x, y)
            check(diff == [], f"reproducible: {cmd}: {os.path.basename(x)} vs {os.path.basename(y)} differ in {diff}")
            counted += len(os.listdir(x))
    # The same again with the default embedded scenario.
    r1 = run(["render", "--out", os.path.join(d, "default-1"), "-q"], d)
    time.sleep(1.1)
    r2 = run(["render", "--out", os.path.join(d, "default-2"), "-q", "--threads", "1"], d)
    check(r1.returncode == 0 and r2.returncode == 0, "reproducible: default render failed")
    check(same_tree(os.path.join(d, "default-1"), os.path.join(d, "default-2")) == [],
          "reproducible: default render differs between runs")
    # A run with --set records the effective scenario, which reproduces it byte for byte.
    r1 = run(["render", "--out", os.path.join(d, "set-1"), "-q", "--set", "psf.sigma_px=1.3",
              "--set", "star[2].electrons=5e4"], d)
    r2 = run(["render", os.path.join(d, "set-1", "scenario.toml"), "--out", os.path.join(d, "set-2"), "-q"], d)
    check(r1.returncode == 0 and r2.returncode == 0, f"reproducible: --set render failed: {r1.stderr}{r2.stderr}")
    # Every file but the manifest, whose command_line says how each was made.
    check(same_tree(os.path.join(d, "set-1"), os.path.join(d, "set-2")) == ["starsim-run.json"],
          "reproducible: the recorded scenario of a --set run does not reproduce it")
    import json
    with open(os.path.join(d, "set-1", "starsim-run.json")) as f:
        m1 = json.load(f)
    with open(os.path.join(d, "set-2", "starsim-run.json")) as f:
        m2 = json.load(f)
    check(m1["command_line"][-4:] == ["--set", "psf.sigma_px=1.3", "--set", "star[2].electrons=5e4"],
          f"reproducible: the manifest does not record the command line: {m1.get('command_line')}")
    m1.pop("command_line"), m2.pop("command_line")
    check(m1 == m2, "reproducible: the manifests differ beyond the command line")
    print("reproducible: render and microstep folders byte-identical across reruns and --threads 1 / 2; "
          "a --set run's scenario.toml reproduces it")


def test_progress():
    d = os.path.join(WORK, "progress")
    os.makedirs(d)
    s = os.path.join(d, "s.toml")
    write(s, RENDER.format(frames=60, seed=3))
    # On a terminal: progress with an ETA on stderr.
    rc, text = stderr_on_terminal([CLI, "render", s, "--out", os.path.join(d, "o1")], d, 30)
    check(rc == 0, "progress: render on a terminal failed")
    check(re.search(r"frames \d+/60", text) is not None, f"progress: no frame count on the terminal: {text[-200:]!r}")
    check("ETA" in text, "progress: no ETA on the terminal")
    # Piped: no progress; -q: nothing on stdout either.
    r = run(["render", s, "--out", os.path.join(d, "o2")], d)
    check(r.returncode == 0 and r.stderr == "", f"progress: stderr not empty when piped: {r.stderr!r}")
    check("60 frame(s)" in r.stdout, "progress: no summary on stdout")
    r = run(["render", s, "--out", os.path.join(d, "o3"), "-q"], d)
    check(r.returncode == 0 and r.stdout == "" and r.stderr == "", "progress: -q is not quiet")
    r = run(["render", s, "--out", os.path.join(d, "o4"), "-v"], d)
    check(r.returncode == 0 and "frames/s" in r.stderr, f"progress: -v gives no timing: {r.stderr!r}")
    print("progress: rate and ETA on a terminal, silent when piped, -q quiet, -v timings")


def test_write_error():
    d = os.path.join(WORK, "write-error")
    os.makedirs(d)
    s = os.path.join(d, "s.toml")
    write(s, RENDER.format(frames=2, seed=4))
    out = os.path.join(d, "out")

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (8000, resource.RLIM_INFINITY))

    for fmt in ("png", "fits", "exr"):
        r = subprocess.run([CLI, "render", s, "--out", out, "--format", fmt], cwd=d, capture_output=True, text=True,
                           preexec_fn=limit)
        check(r.returncode == 1, f"write-error {fmt}: exit {r.returncode}: {r.stderr}")
        check(len(r.stderr.splitlines()) == 1 and f".{fmt}" in r.stderr and "File too large" in r.stderr,
              f"write-error {fmt}: message {r.stderr!r}")
        check(not os.path.exists(out) and siblings(out) == [], f"write-error {fmt}: leftovers")
    print("write-error: a file-size limit gives exit 1 naming the file (png, fits, exr), nothing left")


def test_force():
    d = os.path.join(WORK, "force")
    os.makedirs(os.path.join(d, "mine"))
    write(os.path.join(d, "mine", "notes.txt"), "precious")
    r = run(["render", "--out", "mine", "-q"], d)
    check(r.returncode == 2 and "--force" in r.stderr, f"force: foreign folder not refused: {r.stderr}")
    check(os.listdir(os.path.join(d, "mine")) == ["notes.txt"], "force: the foreign folder changed")
    r = run(["render", "--out", "mine", "-q", "--force"], d)
    check(r.returncode == 0 and not os.path.exists(os.path.join(d, "mine", "notes.txt")), "force: --force did not replace")
    r = run(["render", "--out", "mine", "-q"], d)
    check(r.returncode == 0, "force: a starsim run folder must be replaceable without --force")
    print("force: a foreign folder is refused, --force replaces it, a starsim run is replaced without it")


TESTS = {"kill": test_kill, "lock": test_lock, "signals": test_signals, "reproducible": test_reproducible,
         "progress": test_progress, "write-error": test_write_error, "force": test_force}


def main():
    global CLI, WORK
    CLI, WORK = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    os.environ.pop("SOURCE_DATE_EPOCH", None)
    return run_named(TESTS, WORK, sys.argv[3:])


if __name__ == "__main__":
    sys.exit(main())
