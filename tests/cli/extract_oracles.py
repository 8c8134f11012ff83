"""The analysis library against SEP (Debian's python3-sep) and SExtractor
(Debian's source-extractor), the oracles of issue 12.

usage: extract_oracles.py STARSIM BACKGROUND_MAP_TOOL WORK [CASE ...]
  background : on a star map of the BSC (the embedded Orion scenario, a 12-bit
               2048 x 2048 frame, here with a stray-light gradient added, dithered), the
               mesh background and rms maps (64 px boxes, 3 x 3 median filter)
               agree with sep.Background: level within 0.05 of the rms
               everywhere, rms within 2%, the global values within 0.5%.
  extraction : `starsim extract` against SEP (sep.extract + sep.winpos) and
               SExtractor (XWIN_IMAGE) on 10 random BSC star maps, twice: the
               Orion exposure (0.1 s) and a faint one (0.02 s, V < 7.9, where a
               third of the stars are detectable). Same settings for all three
               (64 px mesh, 3 x 3 filter, 2 px FWHM Gaussian detection filter,
               the same threshold in DN above the background, min area 5,
               deblending 32 / 0.005). Completeness at least each oracle's
               less 2 percentage points, false detections at most its plus 2
               (more complete or cleaner than an oracle is no failure); on the isolated
               stars all three detect, position RMS against truth within 5% of
               the better oracle's, or better, and within 10% of the joint
               Cramer-Rao bound.
  deblending : 150 close pairs (2 to 8 px apart, the second up to 1.5 mag
               fainter) from a CSV catalogue: the pairs resolved (both stars
               detected within 1 px) at least SEP's and SExtractor's less 2
               percentage points, spurious detections at most theirs plus 2.
               (SEP requires minarea pixels of a branch, SExtractor 3.)
The frames are dithered by U(-0.5, 0.5) DN: on raw integer DN the oracles'
histogram medians fall on whole DN and their level is up to 0.5 rms low
(test_background_map), which would shift their effective threshold.
"""
import os
import shutil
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



SKY = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scenarios")
THRESH_SIGMA = 3.0


def starmap(out, frames, sets):
    """Renders FITS star maps (no smear, so the PSF is the Gaussian of sigma 0.9 px); True on success."""
    args = [STARSIM, "starmap", "--out", out, "--force", "-q", "--format", "fits", "--frames", str(frames),
            "--set", "starmap.quicklook=false", "--set", "starmap.regions=false",
            "--set", "motion.rate_deg_s=[0.0, 0.0, 0.0]"]
    for kv in sets:
        args += ["--set", kv]
    p = subprocess.run(args, capture_output=True, text=True)
    check(p.returncode == 0, f"starmap: {p.stderr.strip()}")
    return p.returncode == 0


def dithered(src_dir, frames, dst_dir):
    """Float copies of the frames plus U(-0.5, 0.5) DN (the headers kept: GAIN, SATURATE)."""
    import numpy as np
    from astropy.io import fits
    os.makedirs(dst_dir, exist_ok=True)
    rng = np.random.default_rng(7)
    out = []
    for k in range(frames):
        with fits.open(os.path.join(src_dir, "frame_%04d.fits" % k)) as h:
            data = h[0].data.astype(np.float64) + rng.uniform(-0.5, 0.5, h[0].data.shape)
            hdr = h[0].header.copy()
        for key in ("BZERO", "BSCALE"):
            hdr.pop(key, None)
        f = os.path.join(dst_dir, "frame_%04d.fits" % k)
        fits.PrimaryHDU(data.astype(np.float32), header=hdr).writeto(f, overwrite=True)
        out.append(f)
    return out


def read_truth(path, frames):
    import csv
    t = [[] for _ in range(frames)]
    with open(path) as f:
        for r in csv.DictReader(f):
            if r["in_frame"] == "1":
                t[int(r["frame"])].append((float(r["x_px"]), float(r["y_px"]), float(r["flux_in_frame_e"]),
                                           r["saturated"] == "1"))
    return t


def starsim_extract(frames, out, thr_dn):
    import csv
    import numpy as np
    p = subprocess.run([STARSIM, "extract", *frames, "--out", out, "--force", "-q", "--threshold-dn", repr(thr_dn)],
                       capture_output=True, text=True)
    check(p.returncode == 0, f"extract: {p.stderr.strip()}")
    res = []
    for f in frames:
        stem = os.path.splitext(os.path.basename(f))[0]
        with open(os.path.join(out, stem + ".sources.csv")) as fh:
            rows = list(csv.DictReader(fh))
        res.append(np.array([[float(r["x"]), float(r["y"])] for r in rows]).reshape(-1, 2))
    return res


def sep_extract(frames, thr_dn):
    import numpy as np
    import sep
    from astropy.io import fits
    s = 2.0 / (2.0 * np.sqrt(2.0 * np.log(2.0)))
    g = np.exp(-0.5 * np.arange(-2, 3) ** 2 / s ** 2)
    kernel = np.outer(g, g)
    res = []
    for f in frames:
        data = fits.getdata(f).astype(np.float64)
        b = sep.Background(data, bw=64, bh=64, fw=3, fh=3)
        sub = data - b.back()
        o = sep.extract(sub, thr_dn, minarea=5, filter_kernel=kernel / kernel.sum(), filter_type="conv",
                        deblend_nthresh=32, deblend_cont=0.005)
        rh, _ = sep.flux_radius(sub, o["x"], o["y"], 6.0 * o["a"], 0.5, subpix=5)
        xw, yw, _ = sep.winpos(sub, o["x"], o["y"], 2.0 * rh / 2.355)
        res.append(np.c_[xw, yw])
    return res


def sextractor(frames, thr_dn, work):
    import numpy as np
    param = os.path.join(work, "sex.param")
    with open(param, "w") as fh:
        fh.write("XWIN_IMAGE\nYWIN_IMAGE\n")
    res = []
    for k, f in enumerate(frames):
        cat = os.path.join(work, "sex%d.cat" % k)
        p = subprocess.run(["source-extractor", f, "-c", "/usr/share/source-extractor/default.sex",
                            "-CATALOG_NAME", cat, "-CATALOG_TYPE", "ASCII", "-PARAMETERS_NAME", param,
                            "-THRESH_TYPE", "ABSOLUTE", "-DETECT_THRESH", repr(thr_dn), "-ANALYSIS_THRESH", repr(thr_dn),
                            "-DETECT_MINAREA", "5", "-FILTER_NAME", "/usr/share/source-extractor/gauss_2.0_5x5.conv",
                            "-BACK_SIZE", "64", "-BACK_FILTERSIZE", "3", "-DEBLEND_NTHRESH", "32",
                            "-DEBLEND_MINCONT", "0.005", "-CLEAN", "N", "-VERBOSE_TYPE", "QUIET"],
                           capture_output=True, text=True, cwd=work)
        check(p.returncode == 0, f"source-extractor: {p.stderr.strip()}")
        a = np.loadtxt(cat, ndmin=2) if p.returncode == 0 else np.zeros((0, 2))
        res.append(a[:, 0:2] - 1.0)  # FITS pixels from 1
    return res


def nearest(a, b, r):
    """For each row of a, the index of the nearest row of b within r px, else -1."""
    import numpy as np
    if len(a) == 0 or len(b) == 0:
        return np.full(len(a), -1)
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    j = d.argmin(1)
    return np.where(d[np.arange(len(a)), j] < r, j, -1)


def joint_crb(x, y, flux_e, sigma=0.9, sky_e=32.0, read_e=6.0, gain=5.0):
    """Joint CRB (x, y, flux, sky, width unknown) of a pixel-integrated Gaussian: the x and y bounds."""
    import numpy as np
    from math import erf, sqrt
    phi = np.vectorize(lambda z: 0.5 * (1.0 + erf(z / sqrt(2.0))))
    i = np.arange(int(x) - 7, int(x) + 9)
    j = np.arange(int(y) - 7, int(y) + 9)
    gx = phi((i + 0.5 - x) / sigma) - phi((i - 0.5 - x) / sigma)
    gy = phi((j + 0.5 - y) / sigma) - phi((j - 0.5 - y) / sigma)
    nx = np.exp(-0.5 * ((i + 0.5 - x) / sigma) ** 2) - np.exp(-0.5 * ((i - 0.5 - x) / sigma) ** 2)
    ny = np.exp(-0.5 * ((j + 0.5 - y) / sigma) ** 2) - np.exp(-0.5 * ((j - 0.5 - y) / sigma) ** 2)
    dgx, dgy = -nx / (sigma * sqrt(2 * np.pi)), -ny / (sigma * sqrt(2 * np.pi))
    mx = (i + 0.5 - x) * np.exp(-0.5 * ((i + 0.5 - x) / sigma) ** 2) - (i - 0.5 - x) * np.exp(-0.5 * ((i - 0.5 - x) / sigma) ** 2)
    my = (j + 0.5 - y) * np.exp(-0.5 * ((j + 0.5 - y) / sigma) ** 2) - (j - 0.5 - y) * np.exp(-0.5 * ((j - 0.5 - y) / sigma) ** 2)
    dsx, dsy = -mx / (sigma ** 2 * sqrt(2 * np.pi)), -my / (sigma ** 2 * sqrt(2 * np.pi))
    mu = flux_e * np.outer(gy, gx) + sky_e
    d = [flux_e * np.outer(gy, dgx), flux_e * np.outer(dgy, gx), np.outer(gy, gx), np.ones_like(mu),
         flux_e * (np.outer(gy, dsx) + np.outer(dsy, gx))]
    var = mu + read_e ** 2 + gain ** 2 / 12.0
    fisher = np.array([[np.sum(a * b / var) for b in d] for a in d])
    cov = np.linalg.inv(fisher)
    return sqrt(cov[0, 0]), sqrt(cov[1, 1])


def compare(name, truth, found, iso_r=8.0, edge=5):
    """Completeness, false detections, and per-star errors on the isolated, unsaturated truth stars."""
    import numpy as np
    det = tot = false = nd = 0
    errors = []  # per frame: {truth index: (dx, dy)}
    for t, d in zip(truth, found):
        T = np.array([(a[0], a[1]) for a in t]).reshape(-1, 2)
        m = nearest(T, d, 1.5)
        det += int(np.sum(m >= 0))
        tot += len(T)
        false += int(np.sum(nearest(d, T, 1.5) < 0))
        nd += len(d)
        e = {}
        for i, (x, y, _, sat) in enumerate(t):
            near = np.hypot(T[:, 0] - x, T[:, 1] - y)
            if m[i] < 0 or sat or np.sum(near < iso_r) > 1 or min(x, y) < edge or max(x, y) > 2047 - edge:
                continue
            e[i] = d[m[i]] - (x, y)
        errors.append(e)
    return {"name": name, "completeness": det / tot, "false": false / max(nd, 1), "errors": errors,
            "detected": det, "total": tot}


def extraction_case(label, sets, thr_sigma, frames=10):
    import numpy as np
    work = os.path.join(WORK, "extract-" + label)
    if not starmap(os.path.join(work, "map"), frames, sets):
        return
    files = dithered(os.path.join(work, "map"), frames, os.path.join(work, "dithered"))
    truth = read_truth(os.path.join(work, "map", "truth.csv"), frames)
    # The threshold in DN: thr_sigma x the noise of the sky (read, shot of sky and dark, quantisation, dither).
    sky_e = 320.0 * float([kv for kv in sets if kv.startswith("scene.exposure_s=")][0].split("=")[1]) \
        if any(kv.startswith("scene.exposure_s=") for kv in sets) else 32.0
    rms_dn = np.sqrt((36.0 + sky_e) / 25.0 + 1.0 / 12.0 + 1.0 / 12.0)
    thr = thr_sigma * rms_dn
    res = [compare("starsim", truth, starsim_extract(files, os.path.join(work, "out"), thr)),
           compare("SEP", truth, sep_extract(files, thr)),
           compare("SExtractor", truth, sextractor(files, thr, work))]
    # Common isolated stars.
    common = [set.intersection(*(set(r["errors"][k]) for r in res)) for k in range(frames)]
    for r in res:
        e = np.array([r["errors"][k][i] for k in range(frames) for i in sorted(common[k])]).reshape(-1, 2)
        z = []
        for k in range(frames):
            for i in sorted(common[k]):
                x, y, fl, _ = truth[k][i]
                cx, cy = joint_crb(x, y, fl, sky_e=sky_e)
                z.append((r["errors"][k][i][0] / cx, r["errors"][k][i][1] / cy))
        z = np.array(z).reshape(-1, 2)
        r["rms"] = float(np.sqrt(np.mean(e ** 2))) if len(e) else float("nan")
        r["crb"] = float(np.sqrt(np.mean(z ** 2))) if len(z) else float("nan")
        r["n"] = len(e)
        print(f"extraction {label} (threshold {thr:.3f} DN = {thr_sigma} rms): {r['name']:10s} completeness "
              f"{100 * r['completeness']:.1f}% ({r['detected']}/{r['total']}), false {100 * r['false']:.2f}%, "
              f"position RMS {r['rms']:.4f} px over {r['n']} isolated stars, RMS / CRB {r['crb']:.3f}")
    ss, oracles = res[0], res[1:]
    # One-sided within 2 points: more complete, or fewer false detections, than an oracle is no failure.
    for o in oracles:
        check(ss["completeness"] >= o["completeness"] - 0.02,
              f"{label}: completeness {ss['completeness']:.3f} against {o['name']}'s {o['completeness']:.3f}")
        check(ss["false"] <= o["false"] + 0.02,
              f"{label}: false detections {ss['false']:.3f} against {o['name']}'s {o['false']:.3f}")
    best = min(o["rms"] for o in oracles)
    check(ss["n"] >= 100, f"{label}: only {ss['n']} isolated stars in common")
    check(ss["rms"] <= 1.05 * best, f"{label}: position RMS {ss['rms']:.4f} px against the oracles' best {best:.4f}")
    check(ss["crb"] <= 1.1, f"{label}: position RMS {ss['crb']:.3f} x the Cramer-Rao bound")


def test_extraction():
    extraction_case("orion", [], THRESH_SIGMA)
    extraction_case("faint", ["scene.exposure_s=0.02", "sky.mag_limit=7.9"], THRESH_SIGMA)
    # A low threshold, where noise peaks pass: false detections must agree too.
    extraction_case("faint-low", ["scene.exposure_s=0.02", "sky.mag_limit=7.9"], 1.5, frames=4)


def test_deblending():
    import numpy as np
    work = os.path.join(WORK, "deblend")
    os.makedirs(work, exist_ok=True)
    # Pairs near the boresight (RA 100, Dec 20; 31.87 arcsec per px), 2 to 8 px apart, PA uniform.
    rng = np.random.default_rng(12)
    px_deg = np.degrees(np.arctan(5.5e-3 / 35.6))
    rows, pairs = [], []
    for k in range(150):
        gx, gy = (k % 15 - 7) * 110.0, (k // 15 - 4.5) * 180.0  # px from the centre, on a grid
        sep_px, pa = rng.uniform(2.0, 8.0), rng.uniform(0, 2 * np.pi)
        m1 = rng.uniform(5.0, 6.5)
        m2 = m1 + rng.uniform(0.0, 1.5)
        for j, (dx, dy, m) in enumerate([(0.0, 0.0, m1), (sep_px * np.cos(pa), sep_px * np.sin(pa), m2)]):
            dec = 20.0 + (gy + dy) * px_deg
            ra = 100.0 + (gx + dx) * px_deg / np.cos(np.radians(dec))
            rows.append(f"{2 * k + j + 1},{ra:.8f},{dec:.8f},{m:.3f}")
        pairs.append(sep_px)
    cat = os.path.join(work, "pairs.csv")
    with open(cat, "w") as fh:
        fh.write("id,ra_deg,dec_deg,vmag\n" + "\n".join(rows) + "\n")
    frames = 3
    if not starmap(os.path.join(work, "map"), frames,
                   ["sky.catalogue=\"csv\"", f"sky.file=\"{cat}\"", "sky.mag_limit=9.0", "sky.aberration=\"none\"",
                    "attitude.ra_deg=100.0", "attitude.dec_deg=20.0", "attitude.roll_deg=0.0"]):
        return
    files = dithered(os.path.join(work, "map"), frames, os.path.join(work, "dithered"))
    truth = read_truth(os.path.join(work, "map", "truth.csv"), frames)
    thr = THRESH_SIGMA * np.sqrt((36.0 + 32.0) / 25.0 + 1.0 / 6.0)
    found = {"starsim": starsim_extract(files, os.path.join(work, "out"), thr), "SEP": sep_extract(files, thr),
             "SExtractor": sextractor(files, thr, work)}
    resolved, spurious = {}, {}
    bins = [2, 3, 4, 5, 6, 8]
    for name, res in found.items():
        n = tot = false = nd = 0
        per_bin = [[0, 0] for _ in bins[1:]]
        for t, d in zip(truth, res):
            T = np.array([(a[0], a[1]) for a in t]).reshape(-1, 2)
            m = nearest(T, d, 1.0)
            false += int(np.sum(nearest(d, T, 1.5) < 0))
            nd += len(d)
            for k in range(0, len(T) - 1, 2):  # the truth rows come in catalogue order: pairs adjacent
                sep_px = np.hypot(*(T[k] - T[k + 1]))
                if sep_px > 9.0:
                    continue
                ok = int(m[k] >= 0 and m[k + 1] >= 0 and m[k] != m[k + 1])
                tot += 1
                n += ok
                b = min(max(int(np.searchsorted(bins, sep_px)) - 1, 0), len(per_bin) - 1)
                per_bin[b][0] += ok
                per_bin[b][1] += 1
        resolved[name], spurious[name] = n / max(tot, 1), false / max(nd, 1)
        by_sep = ", ".join(f"{bins[i]}-{bins[i + 1]} px {100 * a / max(b, 1):.0f}%" for i, (a, b) in enumerate(per_bin))
        print(f"deblending: {name:10s} resolves {n}/{tot} pairs ({100 * n / max(tot, 1):.1f}%; {by_sep}); "
              f"detections matching no star {100 * spurious[name]:.2f}%")
    # One-sided: resolving more pairs is better, as long as no more detections are spurious.
    for name in ("SEP", "SExtractor"):
        check(resolved["starsim"] >= resolved[name] - 0.02,
              f"pairs resolved {resolved['starsim']:.3f} against {name}'s {resolved[name]:.3f}")
        check(spurious["starsim"] <= spurious[name] + 0.02,
              f"spurious detections {spurious['starsim']:.3f} against {name}'s {spurious[name]:.3f}")


TESTS = {"background": test_background, "extraction": test_extraction, "deblending": test_deblending}

if __name__ == "__main__":
    import importlib.util
    if not (importlib.util.find_spec("sep") and importlib.util.find_spec("astropy")):
        print("python3-sep or astropy missing: skipped")
        sys.exit(77)
    if any(c in ("extraction", "deblending") for c in sys.argv[4:]) and not shutil.which("source-extractor"):
        print("source-extractor missing: skipped")
        sys.exit(77)
    sys.exit(run_named(TESTS, WORK, sys.argv[4:]))
