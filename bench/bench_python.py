"""bench_python: the Python module's cost over the C++ calls it wraps (issue 14).

usage: PYTHONPATH=build/python /usr/bin/python3 bench/bench_python.py [--calls N] [--frames F] [--rounds R]

(a) Centroid per-call overhead on a 32x32 numpy array: the median over
    rounds of (Python Centroider.centroid per call) - (Centroider::compute per
    call in a C++ loop on a prebuilt image, pystarsim._core._bench), in one run.
    Target: at most 5 us.
(b) A 2048^2 render from Python: Scene.render (the frame handed to numpy, GIL
    released) against Scene::render_into in a C++ loop, interleaved rounds,
    the median of each. Target: within 10% (ratio <= 1.10).
The reference of each is the plain C++ call in the same process, so the
ratio is the binding's cost alone.
"""
import argparse
import json
import statistics
import time

import numpy as np

import pystarsim as ps
from pystarsim._core import _bench


def centroid_case(method, params, img, calls, rounds):
    c = ps.Centroider(method, **params)
    spec = json.dumps(c.params)
    py_t, cpp_t = [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(calls):
            c.centroid(img)
        py_t.append((time.perf_counter() - t0) / calls)
        cpp_t.append(_bench.centroid_seconds(spec, img, calls))
    py, cpp = statistics.median(py_t), statistics.median(cpp_t)
    return py, cpp, statistics.median([p - q for p, q in zip(py_t, cpp_t)])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=20000)
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=7)
    a = ap.parse_args()

    y, x = np.mgrid[0:32, 0:32]
    star = 100.0 + 5000.0 * np.exp(-((x - 15.3) ** 2 + (y - 16.7) ** 2) / (2 * 1.2 ** 2))
    img32 = np.ascontiguousarray(star, dtype=np.float32)
    print("(a) centroid on a 32x32 array, %d calls x %d rounds" % (a.calls, a.rounds))
    print("| method | array | Python per call | C++ per call | overhead | target |")
    print("|---|---|---|---|---|---|")
    worst = 0.0
    for method, params in (("threshold_cog", {"threshold_dn": 150.0}), ("gauss_fit", {})):
        for name, arr in (("float32", img32), ("float64", img32.astype(np.float64))):
            py, cpp, over = centroid_case(method, params, arr, a.calls if method != "gauss_fit" else a.calls // 10,
                                          a.rounds)
            if name == "float32":
                worst = max(worst, over)
            print("| %s | %s | %.2f us | %.2f us | %.2f us | %s |" % (
                method, name, py * 1e6, cpp * 1e6, over * 1e6,
                ("<= 5 us: " + ("PASS" if over <= 5e-6 else "FAIL")) if name == "float32" else "(a conversion)"))

    scenario = ps.Scenario.default().with_set({"camera.width_px": 2048, "camera.height_px": 2048})
    scene = ps.Scene(scenario)
    scene.render()  # warm: page faults of the first frame, TBB start-up
    py_t, cpp_t = [], []
    for r in range(a.rounds):
        t0 = time.perf_counter()
        for f in range(a.frames):
            scene.render(frame=f)
        py_t.append((time.perf_counter() - t0) / a.frames)
        cpp_t.append(_bench.render_seconds(scenario, a.frames))
    py, cpp = statistics.median(py_t), statistics.median(cpp_t)
    ratio = py / cpp
    print()
    print("(b) 2048^2 render, %d frames x %d rounds, interleaved" % (a.frames, a.rounds))
    print("| case | per frame | ratio | target |")
    print("|---|---|---|---|")
    print("| Python Scene.render | %.1f ms | %.3f | <= 1.10: %s |" % (py * 1e3, ratio, "PASS" if ratio <= 1.10 else "FAIL"))
    print("| C++ Scene::render_into | %.1f ms | | |" % (cpp * 1e3))
    print()
    print("centroid overhead %.2f us (target <= 5), render ratio %.3f (target <= 1.10): %s"
          % (worst * 1e6, ratio, "PASS" if worst <= 5e-6 and ratio <= 1.10 else "FAIL"))


if __name__ == "__main__":
    main()
