"""The reference for bench_starmap: the same physics as starsim's bench
scenario, written as a careful numpy + astropy program would write it.

usage: frames_numpy_astropy.py frames OUT --frames N [--fits] [--png]
       frames_numpy_astropy.py starmap --attitudes N [--bsc PATH]

frames : N frames of 2048 x 2048, 100 Gaussian stars (sigma 1 px, pixel-integrated
         by separable erf differences), PRNU 1 %, DSNU, background 200 e-/px/s and dark
         50 e-/s over 0.1 s, Poisson shot noise, 8 e- read noise, gain 5 e-/DN, bias 100,
         12-bit ADC; written as FITS (astropy.io.fits, 16-bit with BZERO, the frame's
         keywords) and/or 16-bit PNG (zlib level 1, filter none, as starsim writes it).
starmap: the BSC read once, then N random attitudes: stars to V 6.5 in the cone,
         projected through a TAN WCS (astropy.wcs), rendered as above on the frame.
Prints one JSON line of timings (s) on stdout.
"""
import json
import math
import struct
import sys
import time
import zlib

T0 = time.perf_counter()
import numpy as np  # noqa: E402
from astropy.io import fits  # noqa: E402

W = H = 2048
EXPOSURE, SIGMA = 0.1, 1.0
PRNU, BG, DARK, DSNU, READ, GAIN, BIAS, BITS, FULL_WELL = 0.01, 200.0, 50.0, 5.0, 8.0, 5.0, 100.0, 12, 18000.0
ERF = np.frompyfunc(math.erf, 1, 1)


def electrons_of(mag):
    # docs/physics.md section 6 defaults: m = 6 -> 990.5 e- in 0.1 s
    return 990.5 * 10 ** (-0.4 * (mag - 6.0))


def render(stars, rng, prnu, dsnu):
    """stars: (x, y, electrons) rows; returns the 12-bit DN frame (uint16)."""
    e = np.full((H, W), BG * EXPOSURE, dtype=np.float64)
    r = 8
    for x, y, n in stars:
        x0, y0 = int(math.floor(x)) - r, int(math.floor(y)) - r
        xs = np.arange(x0, x0 + 2 * r + 2) - 0.5 - x
        ys = np.arange(y0, y0 + 2 * r + 2) - 0.5 - y
        fx = np.diff(ERF(xs / (SIGMA * math.sqrt(2))).astype(float)) * 0.5
        fy = np.diff(ERF(ys / (SIGMA * math.sqrt(2))).astype(float)) * 0.5
        stamp = n * np.outer(fy, fx)
        xa, xb, ya, yb = max(x0, 0), min(x0 + 2 * r + 1, W), max(y0, 0), min(y0 + 2 * r + 1, H)
        if xa < xb and ya < yb:
            e[ya:yb, xa:xb] += stamp[ya - y0:yb - y0, xa - x0:xb - x0]
    e *= prnu
    e += dsnu
    shot = rng.poisson(e).astype(np.float64)
    np.minimum(shot, FULL_WELL, out=shot)
    dn = np.rint(BIAS + (shot + rng.normal(0.0, READ, size=shot.shape)) / GAIN)
    return np.clip(dn, 0, 2 ** BITS - 1).astype(np.uint16)


def write_fits(path, dn, k):
    h = fits.Header()
    h["EXPTIME"] = (EXPOSURE, "[s] exposure time")
    h["GAIN"] = (GAIN, "[e-/ADU] conversion gain")
    h["RDNOISE"] = (READ, "[e-] read noise")
    h["SATURATE"] = (2 ** BITS - 1, "[ADU] saturation level")
    h["BUNIT"] = "adu"
    h["FRAME"] = k
    fits.PrimaryHDU(dn, header=h).writeto(path, overwrite=True)


def write_png(path, dn):
    def chunk(t, b):
        return struct.pack(">I", len(b)) + t + b + struct.pack(">I", zlib.crc32(t + b) & 0xFFFFFFFF)
    raw = np.zeros((H, 1 + 2 * W), dtype=np.uint8)
    raw[:, 1:] = dn.astype(">u2").view(np.uint8).reshape(H, 2 * W)
    body = zlib.compress(raw.tobytes(), 1)
    ihdr = struct.pack(">IIBBBBB", W, H, 16, 0, 0, 0, 0)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", body) + chunk(b"IEND", b""))


def fixed_patterns(rng):
    prnu = 1.0 + PRNU * rng.standard_normal((H, W))
    dsnu = np.maximum(0.0, DARK * EXPOSURE + DSNU * EXPOSURE * rng.standard_normal((H, W)))
    return prnu, dsnu


def cmd_frames(out, n, want_fits, want_png):
    t = {"import": time.perf_counter() - T0}
    rng = np.random.default_rng(5)
    s0 = time.perf_counter()
    prnu, dsnu = fixed_patterns(rng)
    star_rng = np.random.default_rng(1)
    stars = [(star_rng.uniform(20, 2028), star_rng.uniform(20, 2028), electrons_of(star_rng.uniform(2, 7)))
             for _ in range(100)]
    t["patterns"] = time.perf_counter() - s0
    t["render"] = t["fits"] = t["png"] = 0.0
    for k in range(n):
        s0 = time.perf_counter()
        dn = render(stars, rng, prnu, dsnu)
        s1 = time.perf_counter()
        if want_fits:
            write_fits(f"{out}/frame_{k:04d}.fits", dn, k)
        s2 = time.perf_counter()
        if want_png:
            write_png(f"{out}/frame_{k:04d}.png", dn)
        s3 = time.perf_counter()
        t["render"] += s1 - s0
        t["fits"] += s2 - s1
        t["png"] += s3 - s2
    return t


def read_bsc(path):
    ra, dec, mag = [], [], []
    with open(path, encoding="latin-1") as f:
        for line in f:
            p = line.split()
            if len(p) < 3 or line.lstrip().startswith("#"):
                continue
            try:
                d, r, v = float(p[0]), float(p[1]), float(p[2])
            except ValueError:
                continue
            dec.append(d)
            ra.append(r * 15.0)
            mag.append(v)
    return np.radians(np.array(ra)), np.radians(np.array(dec)), np.array(mag)


def cmd_starmap(n, bsc):
    from astropy.wcs import WCS
    t = {"import": time.perf_counter() - T0}
    s0 = time.perf_counter()
    ra, dec, mag = read_bsc(bsc)
    keep = mag < 6.5
    ra, dec, mag = ra[keep], dec[keep], mag[keep]
    vec = np.stack([np.cos(dec) * np.cos(ra), np.cos(dec) * np.sin(ra), np.sin(dec)], axis=1)
    t["catalogue"] = time.perf_counter() - s0
    rng = np.random.default_rng(7)
    prnu, dsnu = fixed_patterns(rng)
    f_px = 1024 / math.tan(math.radians(9.0))
    per = []
    for k in range(n):
        s0 = time.perf_counter()
        b = rng.normal(size=3)
        b /= np.linalg.norm(b)
        a0, d0, roll = math.atan2(b[1], b[0]), math.asin(b[2]), rng.uniform(0, 2 * math.pi)
        cone = vec @ b > math.cos(math.radians(13.5))
        w = WCS(naxis=2)
        w.wcs.ctype = ["RA---TAN", "DEC--TAN"]
        w.wcs.crval = [math.degrees(a0) % 360, math.degrees(d0)]
        w.wcs.crpix = [1024.5, 1024.5]
        s = math.degrees(1 / f_px)
        w.wcs.cd = [[-s * math.cos(roll), s * math.sin(roll)], [s * math.sin(roll), s * math.cos(roll)]]
        x, y = w.all_world2pix(np.degrees(ra[cone]), np.degrees(dec[cone]), 0)
        on = (x > -8) & (x < W + 8) & (y > -8) & (y < H + 8)
        stars = list(zip(x[on], y[on], electrons_of(mag[cone][on])))
        render(stars, rng, prnu, dsnu)
        per.append(time.perf_counter() - s0)
    t["per_map_median"] = float(np.median(per))
    return t


def main():
    a = sys.argv[1:]
    if a and a[0] == "frames":
        n = int(a[a.index("--frames") + 1]) if "--frames" in a else 1
        t = cmd_frames(a[1], n, "--fits" in a, "--png" in a)
    elif a and a[0] == "starmap":
        n = int(a[a.index("--attitudes") + 1]) if "--attitudes" in a else 5
        bsc = a[a.index("--bsc") + 1] if "--bsc" in a else "/usr/share/xplanet/stars/BSC"
        t = cmd_starmap(n, bsc)
    else:
        print(__doc__)
        return 2
    t["total"] = time.perf_counter() - T0
    print(json.dumps(t))
    return 0


if __name__ == "__main__":
    sys.exit(main())
