"""SEP (Debian's python3-sep) on the frames bench_extract times starsim on.

usage: extract_sep.py REPEAT OUT.json FRAME.fits...
Per frame, in-process and timed (median of REPEAT): the mesh background
(64 px boxes, 3 x 3 filter), its subtraction, sep.extract at 3 x the rms map
with the 2 px FWHM Gaussian filter starsim uses (filter_type 'conv'),
minarea 5, deblending 32 / 0.005, then sep.winpos (SExtractor's XWIN) on
every source. Writes {"median_s": [...], "positions": [[[x, y], ...], ...]}.
"""
import json
import sys
import time

import numpy as np
import sep
from astropy.io import fits

repeat, out, frames = int(sys.argv[1]), sys.argv[2], sys.argv[3:]
s = 2.0 / (2.0 * np.sqrt(2.0 * np.log(2.0)))
r = np.arange(-2, 3)
g = np.exp(-0.5 * r ** 2 / s ** 2)
kernel = np.outer(g, g)
kernel /= kernel.sum()
times, positions = [], []
for f in frames:
    data = fits.getdata(f).astype(np.float64)
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        b = sep.Background(data, bw=64, bh=64, fw=3, fh=3)
        sub = data - b.back()
        o = sep.extract(sub, 3.0, err=b.rms(), minarea=5, filter_kernel=kernel, filter_type="conv",
                        deblend_nthresh=32, deblend_cont=0.005)
        # XWIN's Gaussian window: 2 / 2.355 times the half-light diameter, as SExtractor (flux_radius 0.5).
        rh, _ = sep.flux_radius(sub, o["x"], o["y"], 6.0 * o["a"], 0.5, subpix=5)
        xw, yw, _ = sep.winpos(sub, o["x"], o["y"], 2.0 * rh / 2.355)
        t.append(time.perf_counter() - t0)
    times.append(float(np.median(t)))
    positions.append([[float(x), float(y)] for x, y in zip(xw, yw)])
with open(out, "w") as fh:
    json.dump({"median_s": times, "positions": positions}, fh)
