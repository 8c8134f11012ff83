#!/usr/bin/env python3
"""`starsim regress` on the real binary.

  perturb   each perturbation of the physics or the pipeline (fill factor -0.05,
            threshold +5 DN, PSF sigma +5%, another centroider, a polynomial of
            lower order) makes the project's Table 1 study fail with exit 3 and
            a table naming metric, where, baseline, now, difference, tolerance, z
  reruns    the Table 1 study with other seeds, and with --threads 1, passes
  update    --update writes a baseline, a second --update leaves it byte-identical
            and prints "unchanged"; a changed number is flagged by regress and
            --update prints it in its diff and restores the baseline; --update
            refuses --set; a changed study is refused (hash) with exit 2
  junit     --junit writes well-formed JUnit XML, a failure element per failed
            check, byte-identical across reruns
  lab       the lab example (measured frames + a flight model JSON) passes, and
            fails when the centroider changes
  require   a requirement that fails gives exit 3 and names the requirement

usage: regress_checks.py STARSIM_CLI SOURCE_DIR WORK_DIR [TEST ...]
"""
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

from cli_common import check, run_named, write

CLI = SRC = WORK = None

SMALL = """[sweep]
title = "small"
base = "builtin:hu2017"
runs = ["centre_x", "cal_x_uy0125", "cal_x_uy0375", "cal_x_uy0625", "cal_x_uy0875", "edge_x"]
set = ["microstep.frames_per_position=3", "microstep.positions=48"]
replicates = 6
{axis}
[regress]
{regress}
"""


def run(args, cwd=None, **kw):
    return subprocess.run([CLI] + args, cwd=cwd or SRC, capture_output=True, text=True, stdin=subprocess.DEVNULL, **kw)


def table1():
    return os.path.join(SRC, "scenarios", "regress", "table1.toml")


def test_perturb():
    cases = [("fill factor -0.05", "detector.fill_x=0.737"), ("threshold +5 DN", "centroid.threshold_dn=137.6"),
             ("PSF sigma +5%", "psf.sigma_px=0.496"), ("another centroider", "centroid.method=squared_cog"),
             ("polynomial of order 5", "compensation.order=5")]
    for what, s in cases:
        r = run(["regress", table1(), "--set", s])
        check(r.returncode == 3, f"perturb: {what}: exit {r.returncode}, want 3: {r.stderr[-300:]}")
        check("FAIL table1" in r.stdout, f"perturb: {what}: no FAIL line")
        check("| metric | where | baseline | now | difference | tolerance | z |" in r.stdout,
              f"perturb: {what}: no failure table")
        flagged = sum(1 for line in r.stdout.splitlines() if line.startswith("| ") and "|---" not in line) - 1
        print(f"perturb: {what} ({s}): exit {r.returncode}, {flagged} rows in the table")


def test_fieldgrid():
    study = os.path.join(SRC, "scenarios", "regress", "fieldgrid.toml")
    r = run(["regress", study, "--set", "scene.seed=11"])
    check(r.returncode == 0 and "PASS fieldgrid" in r.stdout, f"fieldgrid: rerun with seed 11: exit {r.returncode}: "
          f"{r.stdout[-400:]}{r.stderr[-300:]}")
    r = run(["regress", study, "--set", "psf.field.coma_px_per_deg=0.035"])
    check(r.returncode == 3 and "FAIL fieldgrid" in r.stdout, f"fieldgrid: coma +0.005 px/deg: exit {r.returncode}")
    r = run(["regress", study, "--shard", "1/2", "--out", os.path.join(WORK, "shard")])
    check(r.returncode == 2 and "runs whole" in r.stderr and len(r.stderr.strip().splitlines()) == 1,
          f"fieldgrid: --shard: exit {r.returncode}: {r.stderr}")
    print("fieldgrid: a rerun with another seed passes, 0.005 px/deg more coma fails (exit 3), --shard is refused")


def test_reruns():
    for seed in (1, 99, 123456789):
        r = run(["regress", table1(), "--set", f"scene.seed={seed}"])
        check(r.returncode == 0, f"reruns: seed {seed}: exit {r.returncode}: {r.stdout[-600:]}")
    r = run(["regress", table1(), "--threads", "1"])
    check(r.returncode == 0 and "PASS table1" in r.stdout, f"reruns: --threads 1: exit {r.returncode}")
    print("reruns: Table 1 passes with 3 other seeds and with --threads 1")


def test_update():
    d = os.path.join(WORK, "update")
    os.makedirs(d)
    write(os.path.join(d, "small.toml"), SMALL.format(axis="", regress=""))
    b = os.path.join(d, "small.baseline.toml")
    r = run(["regress", "small.toml"], d)
    check(r.returncode == 2 and "no baseline yet" in r.stderr, f"update: missing baseline: exit {r.returncode}")
    r = run(["regress", "small.toml", "--update"], d)
    check(r.returncode == 0 and "new baseline" in r.stdout, f"update: first --update: {r.returncode} {r.stderr}")
    first = open(b).read()
    r = run(["regress", "small.toml", "--update"], d)
    check(r.returncode == 0 and "unchanged" in r.stdout, f"update: second --update: {r.stdout}")
    check(open(b).read() == first, "update: a second --update changed the file")
    r = run(["regress", "small.toml"], d)
    check(r.returncode == 0 and "PASS small" in r.stdout, f"update: regress after --update: {r.stdout}")
    r = run(["regress", "small.baseline.toml"], d)
    check(r.returncode == 0, "update: regress given the baseline file itself")
    # One number edited by hand: regress flags it, --update restores it and shows it.
    lines = first.splitlines(keepends=True)
    i = next(k for k, l in enumerate(lines) if 'method = "polynomial", metric = "std_dx"' in l)
    mean = lines[i].split("mean = ")[1].split(",")[0]
    lines[i] = lines[i].replace(f"mean = {mean},", f"mean = {float(mean) * 3!r},")
    write(b, "".join(lines))
    r = run(["regress", "small.toml"], d)
    check(r.returncode == 3 and "std_dx" in r.stdout, f"update: edited number not flagged: {r.stdout}")
    r = run(["regress", "small.toml", "--update"], d)
    check(r.returncode == 0 and "1 of" in r.stdout and "~ std_dx" in r.stdout and "polynomial" in r.stdout,
          f"update: diff does not show the number: {r.stdout}")
    check(open(b).read() == first, "update: --update did not restore the baseline")
    r = run(["regress", "small.toml", "--update", "--set", "psf.sigma_px=0.5"], d)
    check(r.returncode == 2 and "--update" in r.stderr, f"update: --update with --set: exit {r.returncode}")
    # The study changed: its baseline no longer applies.
    write(os.path.join(d, "small.toml"), SMALL.format(axis="", regress="").replace("replicates = 6", "replicates = 5"))
    r = run(["regress", "small.toml"], d)
    check(r.returncode == 2 and "study_hash" in r.stderr and r.stdout == "", f"update: changed study: {r.stderr}")
    # Requirements and comparison settings are not part of the study: the baseline still applies.
    write(os.path.join(d, "small.toml"), SMALL.format(axis="", regress='alpha = 0.05\n[[regress.require]]\nmetric = "std_dx"\nmax = 1.0'))
    r = run(["regress", "small.toml"], d)
    check(r.returncode == 0, f"update: a requirement added invalidated the baseline: {r.stderr}")
    print("update: --update writes, reruns unchanged, flags and restores an edited number, refuses --set and stale baselines")


def test_junit():
    d = os.path.join(WORK, "junit")
    os.makedirs(d)
    axis = '[[sweep.axis]]\nkey = "detector.fill_x"\nvalues = [0.75, 1.0]\n'
    write(os.path.join(d, "j.toml"), SMALL.format(axis=axis, regress='[[regress.require]]\nmetric = "std_dx"\nmethod = "polynomial"\nrun = "centre_x"\nimprovement_min_pct = 20'))
    check(run(["regress", "j.toml", "--update", "-q"], d).returncode == 0, "junit: --update")
    for name in ("a.xml", "b.xml"):
        r = run(["regress", "j.toml", "--junit", name], d)
        check(r.returncode == 0, f"junit: {name}: exit {r.returncode}")
    check(open(os.path.join(d, "a.xml")).read() == open(os.path.join(d, "b.xml")).read(), "junit: reruns differ")
    root = ET.parse(os.path.join(d, "a.xml")).getroot()
    check(root.tag == "testsuites" and root.get("failures") == "0" and root.get("tests") == "2",
          f"junit: header {root.attrib}")
    r = run(["regress", "j.toml", "--junit", "c.xml", "--set", "centroid.method=cog"], d)
    check(r.returncode == 3, f"junit: perturbed: exit {r.returncode}")
    root = ET.parse(os.path.join(d, "c.xml")).getroot()
    fails = root.findall("./testsuite/testcase/failure")
    check(len(fails) >= 1 and "| metric | where |" in (fails[0].text or ""), "junit: no failure with the table")
    check("timestamp" not in open(os.path.join(d, "c.xml")).read(), "junit: a timestamp in the file")
    print(f"junit: well-formed, byte-identical reruns; {len(fails)} failure elements when perturbed")


def test_lab():
    study = os.path.join(SRC, "scenarios", "examples", "lab", "lab_regress.toml")
    r = run(["regress", study])
    check(r.returncode == 0 and "PASS lab_regress" in r.stdout, f"lab: exit {r.returncode}: {r.stdout}{r.stderr}")
    r = run(["regress", study, "--set", "centroid.method=cog"])
    check(r.returncode == 3 and "model" in r.stdout, f"lab: another centroider not flagged: exit {r.returncode}")
    print("lab: the measured-frames example passes, and fails with another centroider")


def test_require():
    d = os.path.join(WORK, "require")
    os.makedirs(d)
    req = '[[regress.require]]\ntext = "polynomial hits 1e-4 px"\nmetric = "std_dx"\nmethod = "polynomial"\nrun = "centre_x"\nmax = 1e-4'
    write(os.path.join(d, "q.toml"), SMALL.format(axis="", regress=req))
    check(run(["regress", "q.toml", "--update", "-q"], d).returncode == 0, "require: --update")
    r = run(["regress", "q.toml"], d)
    check(r.returncode == 3 and "requirement failed: polynomial hits 1e-4 px" in r.stdout,
          f"require: exit {r.returncode}: {r.stdout}")
    print("require: a failed requirement exits 3 and is named")


TESTS = {"perturb": test_perturb, "fieldgrid": test_fieldgrid, "reruns": test_reruns, "update": test_update, "junit": test_junit,
         "lab": test_lab, "require": test_require}


def main():
    global CLI, SRC, WORK
    CLI, SRC, WORK = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2]), os.path.abspath(sys.argv[3])
    return run_named(TESTS, WORK, sys.argv[4:])


if __name__ == "__main__":
    sys.exit(main())
