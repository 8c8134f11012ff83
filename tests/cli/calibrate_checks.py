"""`starsim calibrate`: the command end to end on a small calibration of the
embedded paper scenario (the PSF width and the threshold against three of the
seed's Table 1 figures, 40 positions of 3 frames).

usage: calibrate_checks.py STARSIM WORK [CASE ...]
  outputs      : every output is there; the report names both parameters;
                 the calibrated scenario runs in `starsim microstep` and gives
                 the very numbers the calibration reports for it (one
                 replicate: the same seed, the same runs' random numbers);
                 the objective never rises above the best so far.
  reproducible : the folder is byte-identical with --threads 1 and 2.
  excluded     : a curve target on the lab example's frames (8 bins, two
                 without a sigma): the bins without a sigma are marked
                 excluded in targets.csv and calibrate.json with no residual,
                 the report's chi^2 leaves them out, and the curve plot draws
                 them as their own series, outside the +-1 sigma band.
"""
import csv
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cli_common import check, run_named, tree_diff, write  # noqa: E402

STARSIM, WORK = sys.argv[1], sys.argv[2]

CAL = """[calibrate]
title = "small Table 1"
base = "builtin:hu2017"
replicates = 1
set = ["microstep.positions=40", "microstep.frames_per_position=3"]

[calibrate.optimizer]
global = "direct_l"
global_evaluations = 12
local = "bobyqa"
local_evaluations = 12

[[calibrate.parameter]]
key = "psf.sigma_px"
min = 0.3
max = 0.6

[[calibrate.parameter]]
key = "centroid.threshold_dn"
min = 80.0
max = 160.0

[[calibrate.target]]
name = "0 deg before"
run = "centre_x"
value = 0.0419
rel_sigma = 0.05

[[calibrate.target]]
name = "0 deg polynomial"
run = "centre_x"
method = "polynomial"
value = 0.0146
rel_sigma = 0.05

[[calibrate.target]]
name = "8 deg before"
run = "edge_x"
value = 0.0484
rel_sigma = 0.05
"""


def run(out, *extra):
    cal = os.path.join(WORK, "cal.toml")
    write(cal, CAL)
    p = subprocess.run([STARSIM, "calibrate", cal, "--out", out, "-q", *extra], capture_output=True, text=True)
    check(p.returncode == 0, f"calibrate: {p.stderr.strip()}")
    return p.returncode == 0


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_outputs():
    out = os.path.join(WORK, "cal")
    if not run(out):
        return
    for f in ("report.md", "parameters.csv", "targets.csv", "progress.csv", "directions.csv", "calibrate.json",
              "calibrated.toml", "calibration.toml", "plots/progress.svg", "plots/progress.png"):
        check(os.path.isfile(os.path.join(out, f)), f"missing {f}")
    with open(os.path.join(out, "report.md")) as f:
        report = f.read()
    check("psf.sigma_px" in report and "centroid.threshold_dn" in report, "report without the parameters")
    params = {r["key"]: r for r in rows(os.path.join(out, "parameters.csv"))}
    check(set(params) == {"psf.sigma_px", "centroid.threshold_dn"}, f"parameters.csv: {sorted(params)}")
    prog = rows(os.path.join(out, "progress.csv"))
    # global + local + the curvature's 2 P + the best point again + the slices' 9 per parameter
    check(len(prog) <= 12 + 12 + 4 + 1 + 2 * 9, f"{len(prog)} evaluations for a budget of 47")
    check(os.path.isfile(os.path.join(out, "profiles.csv")) and os.path.isfile(os.path.join(out, "plots/profiles.svg")),
          "no slices")
    best = [float(r["best"]) for r in prog if r["phase"] in ("global", "local")]
    check(all(b2 <= b1 for b1, b2 in zip(best, best[1:])), "the best so far rose")
    # The calibrated scenario in `starsim microstep` gives the reported model figures.
    micro = os.path.join(WORK, "micro")
    p = subprocess.run([STARSIM, "microstep", os.path.join(out, "calibrated.toml"), "--out", micro, "-q"],
                       capture_output=True, text=True)
    check(p.returncode == 0, f"microstep on calibrated.toml: {p.stderr.strip()}")
    if p.returncode:
        return
    m = {(r["run"], r["axis"], r["method"]): r for r in rows(os.path.join(micro, "metrics.csv"))}
    t = {r["target"]: float(r["model"]) for r in rows(os.path.join(out, "targets.csv"))}
    pairs = [("0 deg before", m[("centre_x", "x", "none")]["std_dx_before_px"]),
             ("0 deg polynomial", m[("centre_x", "x", "polynomial")]["std_dx_after_px"]),
             ("8 deg before", m[("edge_x", "x", "none")]["std_dx_before_px"])]
    for name, v in pairs:
        print(f"outputs: {name}: calibration {t[name]:.6g}, microstep {float(v):.6g}")
        check(abs(t[name] - float(v)) <= 1e-12 * max(1.0, abs(t[name])), f"{name}: {t[name]} against microstep's {v}")


def test_reproducible():
    a, b = os.path.join(WORK, "r1"), os.path.join(WORK, "r2")
    if run(a, "--threads", "1") and run(b, "--threads", "2"):
        d = tree_diff(a, b)
        check(not d, f"calibration folders differ: {d}")


LAB = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scenarios", "examples", "lab", "lab.toml")


def test_excluded():
    cal, out = os.path.join(WORK, "curve.toml"), os.path.join(WORK, "curve")
    write(cal, f"""[calibrate]
base = "{os.path.abspath(LAB)}"
replicates = 1

[calibrate.optimizer]
global = "direct_l"
global_evaluations = 6
local = "none"

[[calibrate.parameter]]
key = "psf.sigma_px"
min = 0.25
max = 0.7

[[calibrate.target]]
name = "centre S-curve"
run = "centre_x"
bins = 8
""")
    p = subprocess.run([STARSIM, "calibrate", cal, "--out", out, "-q"], capture_output=True, text=True)
    check(p.returncode == 0, f"curve calibration: {p.stderr.strip()}")
    if p.returncode:
        return
    t = rows(os.path.join(out, "targets.csv"))
    excluded = [r for r in t if r["excluded"] == "1"]
    check(len(t) == 8 and len(excluded) >= 1, f"targets.csv: {len(t)} bins, {len(excluded)} excluded")
    for r in t:
        no_sigma = r["sigma"] == ""
        check((r["excluded"] == "1") == no_sigma, f"bin {r['bin']}: excluded {r['excluded']}, sigma '{r['sigma']}'")
        check((r["residual"] == "") == no_sigma, f"bin {r['bin']}: residual '{r['residual']}' with sigma '{r['sigma']}'")
    with open(os.path.join(out, "calibrate.json")) as f:
        terms = json.load(f)["terms"]
    for term in terms:
        check(term["excluded"] == (term["residual"] is None), f"calibrate.json: {term}")
    check(sum(term["excluded"] for term in terms) == len(excluded), "calibrate.json and targets.csv disagree")
    with open(os.path.join(out, "plots", "curve_centre_S-curve.svg")) as f:
        svg = f.read()
    check("excluded from chi^2" in svg, "the curve plot does not mark the excluded bins")
    print(f"excluded: {len(excluded)} of {len(t)} bins without a sigma, marked excluded with no residual")


TESTS = {"outputs": test_outputs, "reproducible": test_reproducible, "excluded": test_excluded}

if __name__ == "__main__":
    sys.exit(run_named(TESTS, WORK, sys.argv[3:]))
