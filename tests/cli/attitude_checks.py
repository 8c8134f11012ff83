"""`starsim attitude`: the attitude Monte Carlo on the embedded seed sensor.

usage: attitude_checks.py STARSIM WORK [CASE ...]
  seed_sensor  : 100 random BSC attitudes of the seed's sensor (builtin:hu2017:
                 sigma 0.47 px, fill factor 0.787 in x, the calibrated lens's
                 coma, astigmatism and curvature): at least 97% identified, no
                 false identification; the uncorrected attitude is off about y
                 by the fill factor's (1 - 0.787) / 2 = 0.1065 px offset
                 (3.40 arcsec) and the position-domain and field models
                 remove it; the report names the sensor and its one change
                 (the k-sigma threshold); every output is there.
  no_lens      : the sharper spot of the sensor before its calibration (sigma
                 0.40 px, fill factor 0.75) without the lens's field
                 aberrations, where pixel locking dominates the centroid
                 error: every model cuts the noise about y (the axis the x
                 S-curve moves) by more than 20%. (On the calibrated sensor's
                 0.47 px spot under the sky's 5-sigma threshold the S-curve is
                 below the noise and the models fitted on a V 4 star add
                 error: README "Attitude accuracy".)
  noise_only   : 150 attitudes with a wide PSF (sigma 1.2 px) and a full fill
                 factor, where centroid errors are mostly photon and read noise:
                 the attitude noise is 0.85 to 1.25 x Shuster's covariance
                 (the thresholded centre of gravity's reported sigma leaves
                 out pixels crossing the threshold and the PRNU: 1.01-1.17
                 here) and 0.8 to 1.25 x the weighted Liebe prediction.
  reproducible : the folder is byte-identical with --threads 1 and 2.
"""
import csv
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cli_common import check, run_named, tree_diff  # noqa: E402

STARSIM, WORK = sys.argv[1], sys.argv[2]


def run(out, n, *extra):
    p = subprocess.run([STARSIM, "attitude", "--out", out, "--attitudes", str(n), "-q", *extra],
                       capture_output=True, text=True)
    check(p.returncode == 0, f"attitude: {p.stderr.strip()}")
    return p.returncode == 0


def summary(out):
    with open(os.path.join(out, "summary.csv")) as f:
        return {(r["model"], r["axis"]): r for r in csv.DictReader(f)}


def frames(out):
    with open(os.path.join(out, "attitudes.csv")) as f:
        return list(csv.DictReader(f))


def test_seed_sensor():
    out = os.path.join(WORK, "seed")
    if not run(out, 100):
        return
    fr = frames(out)
    identified = sum(int(r["identified"]) for r in fr)
    false_ids = sum(int(r["false_ids"]) for r in fr)
    print(f"seed_sensor: {identified}/{len(fr)} identified, {false_ids} false identifications")
    check(identified >= 0.97 * len(fr), f"only {identified} of {len(fr)} identified")
    check(false_ids == 0, f"{false_ids} false identifications")
    s = summary(out)
    offset = (1 - 0.787) / 2 * 206264.806 / (1024.0 / 0.15838444032453627)  # 0.1065 px at f = 1024 / tan 9 deg
    by = float(s[("none", "y")]["bias_arcsec"])
    noise = {m: float(s[(m, "y")]["noise_arcsec"]) for m in
             ("none", "polynomial", "sine", "fourier", "position", "fourier2d", "field")}
    print(f"seed_sensor: bias about y {by:.3f} arcsec (0.1065 px = {offset:.3f}); noise about y: " +
          ", ".join(f"{m} {v:.3f}" for m, v in noise.items()))
    check(abs(by / offset - 1) < 0.1, f"uncorrected bias about y {by} arcsec, expected about {offset:.2f}")
    for m in ("position", "fourier2d", "field"):
        check(abs(float(s[(m, "y")]["bias_arcsec"])) < 0.3, f"{m} leaves a bias about y")
    with open(os.path.join(out, "report.md")) as f:
        report = f.read()
    check("Sensor: builtin:hu2017, " in report and "centroid.threshold = 'k_sigma'" in report,
          "the report does not name the sensor and its change")
    for name in ("summary.csv", "by_stars.csv", "by_mag_limit.csv", "report.md", "scenario.toml",
                 "plots/error_distribution.png", "plots/error_vs_stars.svg", "plots/error_vs_mag_limit.png",
                 "models/correction_polynomial.json", "models/correction_fourier2d.json"):
        check(os.path.isfile(os.path.join(out, name)), f"missing {name}")


def test_no_lens():
    out = os.path.join(WORK, "no_lens")
    if not run(out, 80, "--unset", "psf.field", "--set", "montecarlo.field_model=false", "--set", "psf.sigma_px=0.40",
               "--set", "detector.fill_x=0.75"):
        return
    s = summary(out)
    n0 = float(s[("none", "y")]["noise_arcsec"])
    cut = {m: 1 - float(s[(m, "y")]["noise_arcsec"]) / n0 for m in ("polynomial", "sine", "fourier", "position",
                                                                    "fourier2d")}
    print("no_lens: noise about y cut by " + ", ".join(f"{m} {100 * c:.0f}%" for m, c in cut.items()))
    for m, c in cut.items():
        check(c > 0.2, f"{m} cuts the noise about y by only {100 * c:.0f}%")


def test_noise_only():
    out = os.path.join(WORK, "noise")
    if not run(out, 150, "--unset", "psf.field", "--set", "psf.sigma_px=1.2", "--set", "detector.fill_x=1.0",
               "--set", 'montecarlo.models=["position"]', "--set", "montecarlo.field_model=false"):
        return
    s = summary(out)
    for a in ("x", "y", "z"):
        r = s[("none", a)]
        cov, w = float(r["noise_over_covariance"]), float(r["noise_over_weighted"])
        print(f"noise_only: axis {a}: noise {float(r['noise_arcsec']):.3f} arcsec, / covariance {cov:.3f}, "
              f"/ weighted Liebe {w:.3f}, / Liebe {float(r['noise_over_liebe']):.3f}")
        check(0.85 < cov < 1.25, f"axis {a}: noise / covariance = {cov:.3f}")
        check(0.8 < w < 1.25, f"axis {a}: noise / weighted prediction = {w:.3f}")


def test_reproducible():
    a, b = os.path.join(WORK, "r1"), os.path.join(WORK, "r2")
    if run(a, 12, "--threads", "1") and run(b, 12, "--threads", "2"):
        d = tree_diff(a, b)
        check(not d, f"attitude folders differ: {d}")


TESTS = {"seed_sensor": test_seed_sensor, "no_lens": test_no_lens, "noise_only": test_noise_only,
         "reproducible": test_reproducible}

if __name__ == "__main__":
    sys.exit(run_named(TESTS, WORK, sys.argv[3:]))
