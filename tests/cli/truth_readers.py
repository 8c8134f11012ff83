#!/usr/bin/env python3
"""truth.csv of `starsim render` loads with astropy's default reader (and
pandas' when pandas is installed): one header row, typed columns, NaN for an
empty magnitude. Exit 77 (skipped) when astropy is not importable.

usage: truth_readers.py STARSIM_CLI WORK_DIR
"""
import math
import os
import shutil
import subprocess
import sys

try:
    from astropy.io import ascii as astropy_ascii
except ImportError:
    print("astropy not importable: skipped")
    sys.exit(77)

cli, work = sys.argv[1], sys.argv[2]
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
out = os.path.join(work, "out")
subprocess.run([cli, "render", "--out", out, "-q"], check=True, stderr=subprocess.DEVNULL)
path = os.path.join(out, "truth.csv")

t = astropy_ascii.read(path)  # format guessed, as a user would call it
want = ["frame", "star_id", "x_px", "y_px", "flux_e", "magnitude", "field_x_deg", "field_y_deg", "in_frame",
        "flux_in_frame_e"]
problems = []
if t.colnames != want:
    problems.append(f"astropy columns {t.colnames}")
if len(t) != 12:  # 2 frames x 6 stars of the default scenario
    problems.append(f"astropy read {len(t)} rows, want 12")
if t["x_px"].dtype.kind != "f" or t["in_frame"].dtype.kind not in "iu":
    problems.append(f"astropy types x_px {t['x_px'].dtype}, in_frame {t['in_frame'].dtype}")
mag = t["magnitude"]
masked = [bool(getattr(mag, "mask", [False] * len(mag))[i]) or (isinstance(mag[i], float) and math.isnan(mag[i]))
          for i in range(len(mag))]
if sum(masked) != 2:  # the one star given in electrons, in both frames
    problems.append(f"astropy: {sum(masked)} missing magnitudes, want 2")

try:
    import pandas
    df = pandas.read_csv(path)
    if list(df.columns) != want or len(df) != 12 or df["magnitude"].isna().sum() != 2:
        problems.append("pandas read it differently")
    print("pandas: read", len(df), "rows")
except ImportError:
    print("pandas not installed: only astropy checked")

for p in problems:
    print("FAIL", p)
print(f"astropy read truth.csv: {len(t)} rows, columns {t.colnames}")
sys.exit(1 if problems else 0)
