"""Render a star, centroid it, fit and apply a compensation model, plot.

A star stepped across two pixels in 0.02 px steps (a turntable micro-step
run, as in Hu 2017), each position rendered in 4 noisy frames by starsim's C++
core and centroided with a thresholded centre of gravity. The seed's 7th-order
polynomial of the sub-pixel coordinate is fitted to the pixel-frequency error
(Eq. 10), integrated into a position correction and applied to a second,
independent run. Usage: /usr/bin/python3 compensation.py [OUT.png]
"""
import sys

import matplotlib
matplotlib.use("Agg")  # files only; drop this line in a notebook
import matplotlib.pyplot as plt
import numpy as np

import pystarsim as ps

# A 12-bit camera with a small Gaussian spot (sigma 0.4 px) and a fill factor
# of 0.8 along x: a strong S-curve.
scenario = ps.Scenario.from_dict({
    "scene": {"exposure_s": 0.05, "seed": 7},
    "camera": {"width_px": 64, "height_px": 64, "fov_x_deg": 1.0},
    "psf": {"model": "gaussian", "sigma_px": 0.4},
    "detector": {"fill_x": 0.8, "read_noise_e": 10.0, "gain_e_per_dn": 4.0, "bias_dn": 100.0,
                 "adc_bits": 12},
})
scene = ps.Scene(scenario)
centroider = ps.Centroider("threshold_cog", threshold_dn=200.0, noise=scene.noise_model)


def microstep_run(x_true, y, seed, frames=4, electrons=15000.0):
    """Mean centroid at each position of a star moved along x (frames averaged)."""
    measured = []
    for x in x_true:
        star = scene.with_stars([x], [y], electrons)
        roi = ps.square_window(int(round(x)), int(round(y)), 4)
        xs = [centroider.centroid(star.render(frame=f, seed=seed, window=roi), origin=roi[:2]).x
              for f in range(frames)]
        measured.append(np.mean(xs))
    return np.array(measured)


x_true = 30.0 + 0.02 * np.arange(101)          # two pixels in 0.02 px steps
calibration = ps.analyse(microstep_run(x_true, 32.0, seed=1), truth=x_true)
step_model = ps.fit_step_model(calibration, "polynomial", order=7)   # DX ~ P(UX), Eq. 10
correction = ps.integrate_step_model(step_model)                       # a position correction

test = ps.analyse(microstep_run(x_true + 0.007, 32.2, seed=2), truth=x_true + 0.007)
corrected = correction.correct(test.x, np.full(len(test), 32.2))
before = test.x - test.truth
after = corrected - test.truth
print("pixel-frequency error std(DX): %.4f px; after the polynomial, std(dx_c): %.4f px"
      % tuple(step_model.metrics(calibration)["step"][k] for k in ("std_dx_before_px", "std_dx_after_px")))
print("test run, position error after removing the mean: RMS %.4f px before, %.4f px after"
      % (np.std(before), np.std(after)))

fig, ax = plt.subplots(1, 2, figsize=(10, 4))
ax[0].plot(calibration.step_ux, calibration.DX, ".", label="DX (calibration run)")
u = np.linspace(0, 1, 200)
ax[0].plot(u, step_model.evaluate(u), "-", label="7th-order polynomial")
ax[0].set(xlabel="UX (px)", ylabel="DX (px)", title="pixel-frequency error")
ax[0].legend()
ax[1].plot(test.ux, before - before.mean(), ".", label="before")
ax[1].plot(test.ux, after - after.mean(), ".", label="after")
ax[1].set(xlabel="UX (px)", ylabel="x - truth - mean (px)", title="independent test run")
ax[1].legend()
fig.tight_layout()
fig.savefig(sys.argv[1] if len(sys.argv) > 1 else "compensation.png", dpi=100)
