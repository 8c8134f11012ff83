"""`starsim starmap` checks, with astropy as the independent oracle.

usage: starmap_checks.py STARSIM WORK [CASE ...]
  wcs          : astropy.wcs maps each truth star's pixel back to its RA/Dec within 0.01 px
                 without distortion and 0.05 px with it (TAN / TAN-SIP), at ordinary
                 attitudes, at both poles and at random attitudes; the other keywords
                 (DATE-OBS, MJD-OBS, FOCALLEN, XPIXSZ, YPIXSZ, BIAS) are those of the scenario
  reproducible : the same scenario and seed give byte-identical folders for 1 and 2 threads;
                 --random gives frames at different attitudes, the same on a rerun
  outputs      : the quick-look is an 8-bit PNG with the marks, the region file lists every
                 marked star, the truth loads with astropy's reader and the smear's start and
                 end straddle the light centroid
"""
import math
import os
import subprocess
import sys
import warnings

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cli_common import check, run_named, tree_diff  # noqa: E402

STARSIM, WORK = sys.argv[1], sys.argv[2]


def starmap(out, *args, threads=None):
    cmd = [STARSIM, "starmap", "--out", out, "--force", "-q"] + list(args)
    if threads:
        cmd += ["--threads", str(threads)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    check(p.returncode == 0, f"starmap {' '.join(args)}: exit {p.returncode}: {p.stderr.strip()}")
    return p.returncode == 0


def rows(path):
    from astropy.table import Table
    return Table.read(path, format="ascii.csv")


def wcs_errors_px(folder):
    """Largest distance (px) between each in-frame truth star's catalogue-side RA/Dec and the WCS of its pixel."""
    from astropy.io import fits
    from astropy.wcs import WCS
    import numpy as np
    truth = rows(os.path.join(folder, "truth.csv"))
    worst = 0.0
    frames = sorted(set(int(f) for f in truth["frame"]))
    for k in frames:
        with fits.open(os.path.join(folder, f"frame_{k:04d}.fits")) as h:
            hdr = h[0].header
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # a malformed WCS would warn
                w = WCS(hdr)
            scale_deg = math.hypot(hdr["CD1_1"], hdr["CD2_1"])  # deg per px on axis
        t = truth[(truth["frame"] == k) & (truth["in_frame"] == 1)]
        ra, dec = w.all_pix2world(np.array(t["x_mid_px"]), np.array(t["y_mid_px"]), 0)  # 0-based pixels
        a1, d1 = np.radians(ra), np.radians(dec)
        a2, d2 = np.radians(np.array(t["ra_deg"])), np.radians(np.array(t["dec_deg"]))
        sep = 2 * np.arcsin(np.sqrt(np.sin((d1 - d2) / 2) ** 2 + np.cos(d1) * np.cos(d2) * np.sin((a1 - a2) / 2) ** 2))
        check(len(t) > 0, f"{folder}: frame {k} has no stars on the frame")
        if len(t):
            worst = max(worst, float(np.degrees(sep).max() / scale_deg))
    return worst


def test_wcs():
    cases = [  # (name, limit px, overrides)
        ("plain", 0.01, ["--set", "camera.k1=0.0", "--set", "motion.rate_deg_s=[0.0, 0.0, 0.0]"]),
        ("sip", 0.05, ["--set", "camera.k1=0.05", "--set", "camera.k2=0.2"]),
        ("north-pole", 0.01, ["--set", "camera.k1=0.0", "--set", "attitude.dec_deg=90.0"]),
        ("south-pole-sip", 0.05, ["--set", "attitude.dec_deg=-90.0", "--set", "attitude.roll_deg=-135.0"]),
        ("random", 0.05, ["--random", "--frames", "3", "--set", "camera.k1=-0.03", "--set", "sky.aberration=none"]),
    ]
    for name, limit, args in cases:
        out = os.path.join(WORK, "wcs-" + name)
        if not starmap(out, "--format", "fits", *args):
            continue
        e = wcs_errors_px(out)
        print(f"wcs {name}: largest error {e:.2e} px (limit {limit})")
        check(e < limit, f"wcs {name}: astropy maps a truth pixel {e:.3g} px from its RA/Dec (limit {limit})")
    # The other keywords, from the default scenario's camera and detector.
    from astropy.io import fits
    with fits.open(os.path.join(WORK, "wcs-sip", "frame_0000.fits")) as h:
        hdr = h[0].header
    check(abs(hdr["FOCALLEN"] - 35.6) < 1e-9, f"FOCALLEN {hdr.get('FOCALLEN')} mm, expected 35.6")
    check(hdr["XPIXSZ"] == 5.5 and hdr["YPIXSZ"] == 5.5, "XPIXSZ/YPIXSZ are not 5.5 um")
    check(hdr["BIAS"] == 64.0, f"BIAS {hdr.get('BIAS')}, expected 64")
    check(hdr["DATE-OBS"] == "2026-12-21T19:59:59.950", f"DATE-OBS {hdr.get('DATE-OBS')}: not the exposure start")
    check(abs(hdr["MJD-OBS"] - (61395.8333333 - 0.05 / 86400)) < 1e-6, f"MJD-OBS {hdr.get('MJD-OBS')}")
    check(hdr["CTYPE1"] == "RA---TAN-SIP" and hdr["A_ORDER"] >= 3, "the distorted camera's WCS is not TAN-SIP")


def test_reproducible():
    a, b = os.path.join(WORK, "rep-1"), os.path.join(WORK, "rep-2")
    starmap(a, "--frames", "2", threads=1)
    starmap(b, "--frames", "2", threads=2)
    d = tree_diff(a, b)
    check(not d, f"1 and 2 threads differ in {d}")
    r1, r2 = os.path.join(WORK, "rnd-1"), os.path.join(WORK, "rnd-2")
    starmap(r1, "--random", "--frames", "3", "--format", "fits")
    starmap(r2, "--random", "--frames", "3", "--format", "fits")
    d = tree_diff(r1, r2)
    check(not d, f"--random reruns differ in {d}")
    att = rows(os.path.join(r1, "attitude.csv"))
    check(len(set(zip(att["ra_deg"], att["dec_deg"]))) == 3, "--random frames share an attitude")


def test_outputs():
    out = os.path.join(WORK, "outputs")
    if not starmap(out, "--format", "png", "--set", "starmap.mark_mag_limit=5.0"):
        return
    import numpy as np
    truth = rows(os.path.join(out, "truth.csv"))
    marked = truth[(truth["in_frame"] == 1) & (truth["magnitude"] < 5.0)]
    with open(os.path.join(out, "frame_0000.reg")) as f:
        circles = [line for line in f if line.startswith("circle(")]
    check(len(circles) == len(marked) > 10, f"region file: {len(circles)} circles for {len(marked)} marked stars")
    if circles:
        x, y = (float(v) for v in circles[0][7:].split(",")[:2])
        check(abs(x - 1 - marked["x_px"][0]) < 1e-3 and abs(y - 1 - marked["y_px"][0]) < 1e-3,
              "region circles are not at FITS pixel x + 1, y + 1")
    with open(os.path.join(out, "frame_0000_quicklook.png"), "rb") as f:
        head = f.read(33)
    check(head[:8] == b"\x89PNG\r\n\x1a\n" and head[24] == 8, "the quick-look is not an 8-bit PNG")
    # Smear: the light centroid lies between the track's start and end, and the track is as long
    # as the body rates make it (|w_xy| T f on axis, here about 1.1 px).
    mid_between = np.all(np.abs(truth["x_px"] - (truth["x_start_px"] + truth["x_end_px"]) / 2) < 0.01)
    check(mid_between, "the light centroid is not between the smear's start and end")
    length = np.hypot(truth["x_end_px"] - truth["x_start_px"], truth["y_end_px"] - truth["y_start_px"])
    expect = math.radians(math.hypot(0.05, 0.02)) * 0.1 * 35.6e-3 / 5.5e-6
    check(abs(float(np.median(length)) - expect) < 0.15, f"median smear {float(np.median(length)):.3f} px, expected ~{expect:.3f}")
    sat = truth[truth["saturated"] == 1]
    check(len(sat) > 0 and float(sat["magnitude"].max()) < 3.0, "the saturated flags do not pick the bright stars")


TESTS = {"wcs": test_wcs, "reproducible": test_reproducible, "outputs": test_outputs}

if __name__ == "__main__":
    import importlib.util
    if not importlib.util.find_spec("astropy"):
        print("astropy missing: skipped")
        sys.exit(77)
    sys.exit(run_named(TESTS, WORK, sys.argv[3:]))
