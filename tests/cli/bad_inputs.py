#!/usr/bin/env python3
"""Runs the corpus of bad inputs in bad_inputs.toml through the starsim CLI.

Every case must: exit with code 2 (or the case's `rc`), print exactly one line
on stderr starting with "starsim: error: " and containing each `expect`
substring, write nothing (the scratch folder holds only the case's inputs
afterwards), and use less CPU time (user + system) than the time limit.

usage: bad_inputs.py STARSIM_CLI CORPUS.toml WORK_DIR [--time-limit S] [--only NAME]
"""
import argparse
import os
import resource
import shutil
import subprocess
import sys
import time
import tomllib

BASES = {
    # A small render scenario: one star on a 32 x 24 frame.
    "render": {
        "scene": {"exposure_s": "0.1", "frames": "1", "seed": "7"},
        "camera": {"width_px": "32", "height_px": "24", "pixel_pitch_um": "5.5", "focal_length_mm": "25.0"},
        "photometry": {"aperture_mm": "12.0"},
        "psf": {"model": '"gaussian"', "sigma_px": "0.8"},
        "detector": {"read_noise_e": "5.0", "adc_bits": "12", "full_well_e": "20000.0", "gain_e_per_dn": "4.0"},
        "star": [{"x_px": "12.3", "y_px": "10.7", "electrons": "5000.0"}],
    },
    # A small micro-step scenario: one calibration run of 6 positions.
    "microstep": {
        "scene": {"exposure_s": "0.1", "seed": "7"},
        "camera": {"width_px": "2048", "height_px": "2048", "fov_x_deg": "18.0", "pixel_pitch_um": "5.5"},
        "psf": {"model": '"gaussian"', "sigma_px": "0.4"},
        "detector": {"fill_x": "0.75", "placement": '"insensitive_left"', "read_noise_e": "30.0",
                     "full_well_e": "20000.0", "gain_e_per_dn": "40.0", "bias_dn": "8.0", "adc_bits": "8"},
        "microstep": {"electrons": "40000.0", "positions": "6", "frames_per_position": "2"},
        "microstep.run": [{"name": '"cal"', "direction_deg": "0.0", "role": '"calibration"'}],
        "centroid": {"method": '"threshold_cog"', "threshold_dn": "120.0"},
        "compensation": {"order": "3", "methods": '["polynomial"]'},
    },
    # A small field grid: 3 x 3 points, 12 positions.
    "fieldgrid": {
        "scene": {"exposure_s": "0.1", "seed": "7"},
        "camera": {"width_px": "2048", "height_px": "2048", "fov_x_deg": "18.0"},
        "psf": {"model": '"gaussian"', "sigma_px": "0.45"},
        "detector": {"fill_x": "0.75", "placement": '"insensitive_left"', "read_noise_e": "30.0",
                     "full_well_e": "20000.0", "gain_e_per_dn": "40.0", "bias_dn": "8.0", "adc_bits": "8"},
        "microstep": {"electrons": "40000.0", "positions": "12", "frames_per_position": "2", "window_px": "16"},
        "centroid": {"method": '"threshold_cog"', "threshold_dn": "20.0"},
        "compensation": {"order": "3", "harmonics": "1", "methods": '["position"]'},
        "fieldgrid": {"nx": "3", "ny": "3", "replicates": "2"},
    },
    # A small star map: a 64 x 64 frame of the BSC at Orion's belt.
    "starmap": {
        "scene": {"exposure_s": "0.1", "seed": "7"},
        "camera": {"width_px": "64", "height_px": "64", "fov_x_deg": "2.0"},
        "psf": {"model": '"gaussian"', "sigma_px": "0.8"},
        "detector": {"read_noise_e": "5.0", "adc_bits": "12", "full_well_e": "20000.0", "gain_e_per_dn": "4.0"},
        "sky": {"catalogue": '"bsc"', "mag_limit": "6.0"},
        "attitude": {"ra_deg": "84.05", "dec_deg": "-1.2", "roll_deg": "0.0"},
    },
}
# A small attitude Monte Carlo: the micro-step base, a [sky], 2 attitudes.
BASES["attitude"] = {**BASES["microstep"], "sky": {"catalogue": '"bsc"', "mag_limit": "6.0"},
                     "montecarlo": {"attitudes": "2", "models": '["polynomial"]'}}
# A small calibration: the embedded paper scenario, one parameter, one target.
BASES["calibrate"] = {
    "calibrate": {"base": '"builtin:hu2017"', "replicates": "1"},
    "calibrate.parameter": [{"key": '"psf.sigma_px"', "min": "0.3", "max": "0.5"}],
    "calibrate.target": [{"name": '"centre"', "run": '"centre_x"', "value": "0.0419", "rel_sigma": "0.05"}],
}


def render_toml(doc):
    out = []
    for section, body in doc.items():
        if isinstance(body, list):
            for t in body:
                out.append(f"[[{section}]]")
                out += [f"{k} = {v}" for k, v in t.items() if not isinstance(v, dict)]
                for k, v in t.items():
                    if isinstance(v, dict):
                        out.append(f"[{section}.{k}]")
                        out += [f"{kk} = {vv}" for kk, vv in v.items()]
                out.append("")
            continue
        if not body:
            continue
        out.append(f"[{section}]")
        out += [f"{k} = {v}" for k, v in body.items() if not isinstance(v, dict)]
        out.append("")
        for k, v in body.items():
            if isinstance(v, dict):
                out.append(f"[{section}.{k}]")
                out += [f"{kk} = {vv}" for kk, vv in v.items()]
                out.append("")
    return "\n".join(out) + "\n"


def apply_set(doc, dotted, value):
    """doc[...] = value for a dotted key; 'star[0].x_px' selects an array element,
    'microstep.run[0].name' an element of the array of tables 'microstep.run'."""
    parts = dotted.split(".")
    two = ".".join(parts[:2])
    nested = len(parts) > 2 and "[" not in parts[0] and two.split("[")[0] in doc
    head, rest = (two, parts[2:]) if nested else (parts[0], parts[1:])
    name, idx = head, None
    if "[" in head:
        name, idx = head.split("[")[0], int(head.split("[")[1].rstrip("]"))
    node = doc.setdefault(name, [] if idx is not None else {})
    if idx is not None:
        while len(node) <= idx:
            node.append({})
        node = node[idx]
    for p in rest[:-1]:
        node = node.setdefault(p, {})
    if value is None:
        node.pop(rest[-1], None)
    else:
        node[rest[-1]] = value


MODEL = None  # text of a valid correction-set model JSON ("@model" in `files`)


def png_bytes(w=16, h=16):
    """A valid 8-bit grey PNG of zeros ("@png" in `files`)."""
    import struct
    import zlib
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
    raw = b"".join(b"\0" + bytes(w) for _ in range(h))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def make_model(cli, work):
    """A real model file: the micro-step base scenario run once."""
    import copy
    doc = copy.deepcopy(BASES["microstep"])
    doc["compensation"]["methods"] = '["polynomial", "integrated"]'
    d = os.path.join(work, "model-run")
    os.makedirs(d)
    with open(os.path.join(d, "s.toml"), "w") as f:
        f.write(render_toml(doc))
    subprocess.run([cli, "microstep", "s.toml", "--out", "out", "-q"], cwd=d, check=True)
    with open(os.path.join(d, "out", "models", "correction_integrated.json")) as f:
        return f.read()


def build_case(case, work):
    """Writes the case's files into `work`; returns the command line."""
    files = case.get("files", {})
    for name, text in files.items():
        os.makedirs(os.path.dirname(os.path.join(work, name)), exist_ok=True)
        if text == "@png":
            with open(os.path.join(work, name), "wb") as f:
                f.write(png_bytes())
            continue
        with open(os.path.join(work, name), "w") as f:
            f.write(MODEL if text == "@model" else text)
    for name in case.get("fifos", []):
        os.mkfifo(os.path.join(work, name))
    for name in case.get("folders", []):
        os.makedirs(os.path.join(work, name), exist_ok=True)
    for name, size in case.get("big_files", {}).items():
        with open(os.path.join(work, name), "wb") as f:
            f.truncate(size)
    command = case.get("command", "render")
    args = [command] if command else []
    if "text" in case or "set" in case or "unset" in case or "append" in case or "base" in case:
        import copy
        doc = copy.deepcopy(BASES.get(case.get("base", command), {}))
        for k, v in case.get("set", {}).items():
            apply_set(doc, k, v)
        for k in case.get("unset", []):
            apply_set(doc, k, None)
        text = case["text"] if "text" in case else render_toml(doc) + case.get("append", "")
        with open(os.path.join(work, "s.toml"), "w") as f:
            f.write(text)
        if "s.toml" not in case.get("args", []):
            args.append("s.toml")
    args += case.get("args", ["--out", "out"] if command in ("render", "microstep", "sweep", "fieldgrid", "starmap",
                                                             "attitude", "calibrate") else [])
    return args


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cli")
    ap.add_argument("corpus")
    ap.add_argument("work")
    ap.add_argument("--time-limit", type=float, default=1.0)
    ap.add_argument("--only")
    ap.add_argument("--show", action="store_true", help="print every message")
    ap.add_argument("--skip-rlimit", action="store_true",
                    help="skip the cases run under an address-space limit (sanitizers need a huge address space)")
    a = ap.parse_args()
    with open(a.corpus, "rb") as f:
        cases = tomllib.load(f)["case"]
    if a.only:
        cases = [c for c in cases if c["name"] == a.only]
    skipped = 0
    if a.skip_rlimit:
        skipped = sum(1 for c in cases if "rlimit_as_mb" in c)
        cases = [c for c in cases if "rlimit_as_mb" not in c]
    names = [c["name"] for c in cases]
    assert len(names) == len(set(names)), "case names must be unique"
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    global MODEL
    MODEL = make_model(a.cli, a.work)
    failures, kinds, slowest = [], {}, (0.0, "")
    for i, case in enumerate(cases):
        work = os.path.join(a.work, f"{i:03d}")
        os.makedirs(work)
        args = build_case(case, work)
        before = sorted(os.listdir(work))
        snapshot = {n: os.path.getsize(os.path.join(work, n)) for n in before
                    if os.path.isfile(os.path.join(work, n)) and not os.path.islink(os.path.join(work, n))}
        limit = case.get("rlimit_as_mb")

        def preexec(limit=limit):
            if limit:
                resource.setrlimit(resource.RLIMIT_AS, (limit << 20, resource.RLIM_INFINITY))

        t0 = time.monotonic()
        ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        try:
            p = subprocess.run([a.cli] + args, cwd=work, capture_output=True, text=True, preexec_fn=preexec,
                               timeout=max(10.0, 10 * a.time_limit), stdin=subprocess.DEVNULL)
            rc, out, err = p.returncode, p.stdout, p.stderr
        except subprocess.TimeoutExpired:
            rc, out, err = "timeout", "", ""
        wall = time.monotonic() - t0
        ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        # CPU time of the run (user + system): the work the input causes, not
        # inflated when other tests load the machine.
        dt = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
        slowest = max(slowest, (dt, case["name"]))
        after = sorted(os.listdir(work))
        problems = []
        want_rc = case.get("rc", 2)
        if rc != want_rc:
            problems.append(f"exit {rc}, want {want_rc}")
        lines = err.splitlines()
        if len(lines) != 1:
            problems.append(f"{len(lines)} stderr lines")
        elif not lines[0].startswith("starsim: error: "):
            problems.append("no 'starsim: error: ' prefix")
        for s in case.get("expect", []):
            if s not in err:
                problems.append(f"message lacks {s!r}")
        if out:
            problems.append("wrote to stdout")
        if after != before:
            problems.append(f"files changed: {sorted(set(after) ^ set(before))}")
        for n, size in snapshot.items():
            if os.path.getsize(os.path.join(work, n)) != size:
                problems.append(f"{n} changed")
        if dt > a.time_limit:
            problems.append(f"took {dt:.2f} s of CPU > {a.time_limit} s (wall {wall:.2f} s)")
        if a.show:
            print(f"{case['name']}: {err.strip()}")
        kinds[case.get("kind", "other")] = kinds.get(case.get("kind", "other"), 0) + 1
        if problems:
            failures.append(f"{case['name']}: {'; '.join(problems)}\n    args: {' '.join(args)}\n    stderr: {err.strip()}")
    for f in failures:
        print("FAIL", f)
    summary = ", ".join(f"{k} {v}" for k, v in sorted(kinds.items()))
    print(f"{len(cases) - len(failures)}/{len(cases)} bad inputs refused as required ({summary}); "
          f"slowest {slowest[0]:.2f} s CPU ({slowest[1]})" + (f"; {skipped} rlimit cases skipped" if skipped else ""))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
