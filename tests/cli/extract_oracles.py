"""The analysis library against SEP (Debian's python3-sep), the oracle of issue 12.

usage: extract_oracles.py STARSIM BACKGROUND_MAP_TOOL WORK [CASE ...]
  background : on a star map of the BSC (the embedded Orion scenario, a 12-bit
               2048 x 2048 frame, here with a stray-light gradient added, dithered), the
               mesh background and rms maps (64 px boxes, 3 x 3 median filter)
               agree with sep.Background: level within 0.05 of the rms
               everywhere, rms within 2%, the global values within 0.5%.
"""
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cli_common import check, run_named  # noqa: E402

STARSIM, TOOL, WORK = sys.argv[1], sys.argv[2], sys.argv[3]


def test_background():
    import numpy as np
    import sep
    from astropy.io import fits
    out = os.path.join(WORK, "map")
    p = subprocess.run([STARSIM, "starmap", "--out", out, "--force", "-q", "--format", "fits",
                        "--set", "starmap.quicklook=false", "--set", "starmap.regions=false"],
                       capture_output=True, text=True)
    check(p.returncode == 0, f"starmap: {p.stderr.strip()}")
    if p.returncode:
        return
    data = fits.getdata(os.path.join(out, "frame_0000.fits")).astype(np.float64)
    # Stray light: a gradient of 40 DN across the frame plus a broad glow. The
    # DN are dithered by U(-0.5, 0.5): on integer data SEP's histogram median
    # falls on whole DN (its bins are far narrower than 1 DN), so its level is
    # quantised; starsim's grouped median is not (test_background_map).
    y, x = np.mgrid[0:data.shape[0], 0:data.shape[1]]
    rng = np.random.default_rng(3)
    data = data + 0.02 * x + 30.0 * np.exp(-((x - 1500.0) ** 2 + (y - 600.0) ** 2) / (2 * 400.0 ** 2))
    data += rng.uniform(-0.5, 0.5, size=data.shape)
    frame = os.path.join(WORK, "frame.fits")
    fits.PrimaryHDU(data.astype(np.float32)).writeto(frame, overwrite=True)
    level_f, rms_f = os.path.join(WORK, "level.fits"), os.path.join(WORK, "rms.fits")
    p = subprocess.run([TOOL, frame, level_f, rms_f, "64", "3"], capture_output=True, text=True)
    check(p.returncode == 0, f"background_map_tool: {p.stderr.strip()}")
    if p.returncode:
        return
    glevel, grms = (float(v) for v in p.stdout.split())
    level, rms = fits.getdata(level_f).astype(np.float64), fits.getdata(rms_f).astype(np.float64)
    b = sep.Background(np.ascontiguousarray(data), bw=64, bh=64, fw=3, fh=3)
    dl = np.abs(level - b.back()) / b.globalrms
    dr = np.abs(rms / b.rms() - 1)
    print(f"background: level |starsim - SEP| <= {dl.max():.4f} rms (median {np.median(dl):.4f}); "
          f"rms <= {dr.max():.4f} (median {np.median(dr):.4f}); global {glevel:.4f} / {b.globalback:.4f}, "
          f"{grms:.4f} / {b.globalrms:.4f}")
    check(dl.max() < 0.05, f"background level differs from SEP's by up to {dl.max():.3f} of the rms")
    check(dr.max() < 0.02, f"background rms differs from SEP's by up to {100 * dr.max():.2f}%")
    check(abs(glevel / b.globalback - 1) < 0.005 and abs(grms / b.globalrms - 1) < 0.005,
          f"global background {glevel}, {grms} against SEP's {b.globalback}, {b.globalrms}")


TESTS = {"background": test_background}

if __name__ == "__main__":
    import importlib.util
    if not (importlib.util.find_spec("sep") and importlib.util.find_spec("astropy")):
        print("python3-sep or astropy missing: skipped")
        sys.exit(77)
    sys.exit(run_named(TESTS, WORK, sys.argv[4:]))
