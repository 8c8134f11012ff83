"""`starsim extract`: its outputs, their reproducibility, and the model it applies.

usage: extract_checks.py STARSIM WORK [CASE ...]
  outputs      : on two frames of the embedded (smeared) star map, FITS and PNG,
                 the per-frame CSV and FITS tables hold the same sources
                 (astropy reads the table), frames.csv and extract.json say
                 what was done, and every isolated unsaturated star brighter
                 than V 5 is found within 0.1 px of its light centroid.
  reproducible : the folder is byte-identical with --threads 1 and 2 and on a rerun.
  model        : --model adds x_corrected, y_corrected equal to what
                 `starsim compensate` makes of the same centroids.
"""
import csv
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cli_common import check, run_named, tree_diff  # noqa: E402

STARSIM, WORK = sys.argv[1], sys.argv[2]


def run(*args):
    p = subprocess.run([STARSIM, *args], capture_output=True, text=True)
    check(p.returncode == 0, f"{' '.join(args[:2])}: {p.stderr.strip()}")
    return p


def star_map():
    out = os.path.join(WORK, "map")
    if not os.path.isdir(out):
        run("starmap", "--out", out, "-q", "--frames", "2", "--format", "fits,png",
            "--set", "starmap.quicklook=false", "--set", "starmap.regions=false")
    return out


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_outputs():
    m = star_map()
    out = os.path.join(WORK, "out")
    run("extract", os.path.join(m, "frame_0000.fits"), os.path.join(m, "frame_0001.png"), "--out", out, "-q")
    names = sorted(os.listdir(out))
    check(names == ["extract.json", "frame_0000.sources.csv", "frame_0000.sources.fits", "frame_0001.sources.csv",
                    "frame_0001.sources.fits", "frames.csv", "starsim-run.json"], f"outputs: {names}")
    src = rows(os.path.join(out, "frame_0000.sources.csv"))
    check(len(src) > 30, f"only {len(src)} sources")
    try:
        from astropy.io import fits
        with fits.open(os.path.join(out, "frame_0000.sources.fits")) as h:
            t = h["SOURCES"].data
            check(len(t) == len(src), f"FITS table has {len(t)} rows, the CSV {len(src)}")
            for col in ("x", "y", "sigma_x", "flux_dn", "flags"):
                same = all(float(a[col]) == float(b) for a, b in zip(src, t[col]))
                check(same, f"FITS column {col} differs from the CSV")
            check(h["SOURCES"].columns["x"].unit == "px", "the x column has no unit px")
            check(h["SOURCES"].header["FILENAME"] == "frame_0000.fits", "FILENAME keyword")
    except ImportError:
        print("astropy missing: FITS table not read")
    fr = rows(os.path.join(out, "frames.csv"))
    check([r["frame"] for r in fr] == ["frame_0000.fits", "frame_0001.png"], f"frames.csv: {fr}")
    check(fr[0]["gain_e_per_dn"] == "5" and fr[0]["saturation_dn"] == "4064",
          f"gain and saturation from the FITS header: {fr[0]}")
    with open(os.path.join(out, "extract.json")) as f:
        settings = json.load(f)
    check(settings["centroider"]["method"] == "gauss_fit" and settings["frames"] == 2, f"extract.json: {settings}")
    # The truth's bright stars are found where they are.
    everyone = [r for r in rows(os.path.join(m, "truth.csv")) if r["frame"] == "0"]

    def isolated(r):
        x, y = float(r["x_px"]), float(r["y_px"])
        return sum((float(o["x_px"]) - x) ** 2 + (float(o["y_px"]) - y) ** 2 < 100.0 for o in everyone) == 1
    truth = [r for r in everyone if r["in_frame"] == "1" and float(r["magnitude"]) < 5.0 and r["saturated"] == "0"
             and isolated(r)]
    worst = 0.0
    for t in truth:
        x, y = float(t["x_px"]), float(t["y_px"])  # the light centroid of the smeared track
        d = min(((float(s["x"]) - x) ** 2 + (float(s["y"]) - y) ** 2) ** 0.5 for s in src)
        worst = max(worst, d)
    print(f"outputs: {len(src)} sources, {len(truth)} stars brighter than V 5, farthest {worst:.3f} px")
    check(len(truth) > 5 and worst < 0.1, f"a bright star is {worst:.3f} px from every source")


def test_reproducible():
    m = star_map()
    frames = [os.path.join(m, "frame_0000.fits"), os.path.join(m, "frame_0001.fits")]
    a, b, c = (os.path.join(WORK, n) for n in ("r1", "r2", "r3"))
    run("extract", *frames, "--out", a, "-q", "--threads", "1")
    run("extract", *frames, "--out", b, "-q", "--threads", "2")
    run("extract", *frames, "--out", c, "-q")
    run("extract", *frames, "--out", c, "-q")
    for other in (b, c):
        d = tree_diff(a, other)
        check(not d, f"extract folders differ: {d}")


def test_model():
    m = star_map()
    ms = os.path.join(WORK, "microstep")
    run("microstep", "--out", ms, "-q")
    model = os.path.join(ms, "models", "correction_integrated.json")
    out = os.path.join(WORK, "with-model")
    run("extract", os.path.join(m, "frame_0000.fits"), "--out", out, "-q", "--model", model)
    src = rows(os.path.join(out, "frame_0000.sources.csv"))
    check("x_corrected" in src[0], "no x_corrected column")
    plain = os.path.join(WORK, "plain.csv")
    with open(plain, "w") as f:
        f.write("x,y\n" + "".join(f"{s['x']},{s['y']}\n" for s in src))
    p = run("compensate", model, plain)
    comp = list(csv.DictReader(p.stdout.splitlines()))
    same = len(comp) == len(src) and all(a["x_corrected"] == b["x_corrected"] and a["y_corrected"] == b["y_corrected"]
                                         for a, b in zip(src, comp))
    check(same, "extract --model and starsim compensate disagree")
    moved = max(abs(float(s["x_corrected"]) - float(s["x"])) for s in src)
    print(f"model: {len(src)} sources corrected, largest correction {moved:.4f} px")
    check(0 < moved < 1.0, f"largest correction {moved} px")


TESTS = {"outputs": test_outputs, "reproducible": test_reproducible, "model": test_model}

if __name__ == "__main__":
    sys.exit(run_named(TESTS, WORK, sys.argv[3:]))
