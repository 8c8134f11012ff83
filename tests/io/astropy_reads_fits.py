"""astropy reads the FITS files written by starsim (test_io's astropy fixture):
data[y, x] equals starsim's image(x, y), and the header keywords and the
scenario are as starsim set them. Usage: astropy_reads_fits.py DIR
Exit 0 = pass, 1 = fail, 77 = skipped (astropy not importable)."""
import json
import os
import re
import sys

try:
    import numpy as np
    from astropy.io import fits
except ImportError as e:  # pragma: no cover
    print(f"SKIPPED: {sys.executable} cannot import astropy/numpy ({e})")
    sys.exit(77)

folder = sys.argv[1]
expected = json.load(open(os.path.join(folder, "expected.json")))
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


def scenario_from_history(cards):
    lines = []
    for c in cards:
        c = str(c).rstrip(" ")
        if c.startswith("SCN+"):
            lines[-1] += c[4:]
        elif c == "SCN" or c.startswith("SCN "):
            lines.append(c[4:])
    text = "\n".join(lines)
    return re.sub(r"%([0-9A-F]{2})", lambda m: chr(int(m.group(1), 16)), text)


for name, exp in expected.items():
    with fits.open(os.path.join(folder, name)) as hdul:
        hdu = hdul[0]
        h = hdu.header
        data = hdu.data
        w, hgt = exp["width"], exp["height"]
        check(h["BITPIX"] == exp["bitpix"], f"{name}: BITPIX {h['BITPIX']} != {exp['bitpix']}")
        check(data.shape == (hgt, w), f"{name}: shape {data.shape} != {(hgt, w)}")
        pix = np.array(exp["pixels"], dtype=np.float64).reshape(hgt, w)  # pix[y, x] = image(x, y)
        for y in range(hgt):
            for x in range(w):
                if float(data[y, x]) != pix[y, x]:
                    failures.append(f"{name}: data[{y}, {x}] = {data[y, x]} != image({x}, {y}) = {pix[y, x]}")
        if exp["bitpix"] == 16:
            check(data.dtype == np.uint16, f"{name}: dtype {data.dtype} is not uint16 (BZERO not applied?)")
            check(int(data.max()) > 32767, f"{name}: max {data.max()} should exceed 32767")
        check(h["EXPTIME"] == exp["exptime"], f"{name}: EXPTIME {h.get('EXPTIME')}")
        check(h["GAIN"] == exp["gain"], f"{name}: GAIN {h.get('GAIN')}")
        check(h["RDNOISE"] == exp["rdnoise"], f"{name}: RDNOISE {h.get('RDNOISE')}")
        check(h["SATURATE"] == exp["saturate"], f"{name}: SATURATE {h.get('SATURATE')}")
        check(h["BUNIT"] == exp["bunit"], f"{name}: BUNIT {h.get('BUNIT')}")
        check(h["SEED"] == exp["seed"], f"{name}: SEED {h.get('SEED')}")
        check("x+1" in h["PIXCONV"], f"{name}: PIXCONV {h.get('PIXCONV')}")
        check("DATE" in h, f"{name}: no DATE")
        scen = scenario_from_history(h.get("HISTORY", []))
        check(scen == exp["scenario"], f"{name}: scenario {scen!r} != {exp['scenario']!r}")

if failures:
    print("\n".join(failures))
    sys.exit(1)
print(f"astropy {__import__('astropy').__version__} read {len(expected)} files: data[y, x] == image(x, y), keywords ok")
