"""Frames from Python: bit-identical to `starsim render`, zero-copy, any window or thread count."""
import warnings

import numpy as np
import pytest
from astropy.io import fits

import pystarsim as ps
from conftest import run_cli


def test_frames_are_bit_identical_to_the_command_lines(cli, tmp_path):
    out = tmp_path / "cli"
    run_cli(cli, "render", "--out", out, "--frames", 3, "--seed", 11, "--format", "fits")
    scene = ps.Scene(ps.Scenario.default())
    for f in range(3):
        ref = fits.getdata(out / ("frame_%04d.fits" % f)).astype(np.float32)
        img = scene.render(frame=f, seed=11)
        assert img.dtype == np.float32 and img.shape == ref.shape
        assert np.array_equal(img, ref), "frame %d differs" % f


def test_the_default_seed_is_the_scenarios(cli, tmp_path):
    out = tmp_path / "cli"
    run_cli(cli, "render", "--out", out, "--format", "fits")
    ref = fits.getdata(out / "frame_0000.fits").astype(np.float32)
    assert np.array_equal(ps.Scene(ps.Scenario.default()).render(), ref)


def test_a_frame_is_handed_to_numpy_without_a_copy():
    img = ps.Scene(ps.Scenario.default()).render()
    assert not img.flags.owndata and img.base is not None  # owned by the C++ image (a capsule)
    assert img.flags.c_contiguous and img.flags.writeable
    e = ps.Scene(ps.Scenario.default()).expected_electrons()
    assert not e.flags.owndata and e.dtype == np.float64


def test_a_window_has_the_full_frames_pixels():
    scene = ps.Scene(ps.Scenario.default())
    full = scene.render(frame=2, seed=5)
    x0, y0, w, h = 13, 7, 40, 30
    part = scene.render(frame=2, seed=5, window=(x0, y0, w, h))
    assert np.array_equal(part, full[y0:y0 + h, x0:x0 + w])
    with pytest.raises(ValueError, match="inside the"):
        scene.render(window=(250, 0, 10, 10))


def test_the_thread_count_does_not_change_a_frame():
    scene = ps.Scene(ps.Scenario.default())
    assert np.array_equal(scene.render(seed=9, threads=1), scene.render(seed=9, threads=2))


def test_the_detector_chain_on_the_expected_electrons_is_the_render():
    scene = ps.Scene(ps.Scenario.default())
    e = scene.expected_electrons()
    d = scene.detector
    assert np.array_equal(d.expose(e, scene.exposure_s, seed=4, frame=1), scene.render(frame=1, seed=4))
    assert np.array_equal(d.noise_free_dn(e, scene.exposure_s, seed=4), scene.noise_free(seed=4))
    # a window of the chain: the same RNG per full-frame pixel
    win = d.expose(e[10:30, 20:50], scene.exposure_s, seed=4, frame=1, origin=(20, 10))
    assert np.array_equal(win, scene.render(frame=1, seed=4)[10:30, 20:50])


def test_the_expected_electrons_hold_the_stars_flux_times_the_fill_factor():
    s = ps.Scenario.from_dict({
        "camera": {"width_px": 64, "height_px": 64, "fov_x_deg": 1.0},
        "psf": {"sigma_px": 1.1},
        "detector": {"fill_x": 0.7, "fill_y": 0.9},
        "star": [{"x_px": 30.3, "y_px": 33.8, "electrons": 1.0e5}],
    })
    e = ps.Scene(s).expected_electrons()
    assert e.sum() == pytest.approx(1.0e5 * 0.7 * 0.9, rel=1e-9)


def test_noisy_frames_scatter_as_shot_and_read_noise_predict():
    # z-test per pixel pooled over frames: mean and variance of DN against the
    # noise-free mean and gain * mean + read^2 + 1/12, with a correction for the pixel count.
    s = ps.Scenario.from_dict({
        "camera": {"width_px": 16, "height_px": 16, "fov_x_deg": 1.0},
        "psf": {"sigma_px": 2.0},
        "detector": {"read_noise_e": 4.0, "gain_e_per_dn": 2.0, "bias_dn": 50.0, "adc_bits": 16},
        "star": [{"x_px": 7.4, "y_px": 8.1, "electrons": 4.0e4}],
    })
    scene = ps.Scene(s)
    n = 400
    frames = np.stack([scene.render(frame=f) for f in range(n)]).astype(np.float64)
    mu_e = scene.expected_electrons()
    mean_dn = 50.0 + mu_e / 2.0
    var_dn = mu_e / 4.0 + (4.0 / 2.0) ** 2 + 1.0 / 12.0
    z = (frames.mean(axis=0) - mean_dn) / np.sqrt(var_dn / n)
    # |z| < 4.5 for every one of 256 pixels: a false alarm rate of about 1.7e-3 per run
    assert np.abs(z).max() < 4.5
    ratio = frames.var(axis=0, ddof=1) / var_dn
    assert abs(ratio.mean() - 1.0) < 0.03


def test_moved_stars_render_as_the_same_star_in_a_scenario():
    base = {
        "camera": {"width_px": 40, "height_px": 40, "fov_x_deg": 1.0},
        "psf": {"sigma_px": 0.7},
        "detector": {"read_noise_e": 2.0},
    }
    scene = ps.Scene(ps.Scenario.from_dict(base))
    moved = scene.with_stars([12.25, 30.5], [20.75, 9.0], [5000.0, 8000.0])
    fixed = ps.Scene(ps.Scenario.from_dict(dict(base, star=[
        {"id": 1, "x_px": 12.25, "y_px": 20.75, "electrons": 5000.0},
        {"id": 2, "x_px": 30.5, "y_px": 9.0, "electrons": 8000.0}])))
    assert np.array_equal(moved.render(frame=3), fixed.render(frame=3))
    assert list(moved.stars["id"]) == [1, 2]
    with pytest.raises(ValueError, match="same length"):
        scene.with_stars([1.0, 2.0], [1.0], 10.0)


def test_stars_not_fully_rendered_are_warned_about():
    s = ps.Scenario.from_dict({
        "camera": {"width_px": 32, "height_px": 32, "fov_x_deg": 1.0},
        "star": [{"x_px": 31.8, "y_px": 5.0, "electrons": 1000.0}],
    })
    scene = ps.Scene(s)
    assert len(scene.warnings) == 1 and "star" in scene.warnings[0]
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        ps.run("render", s, formats="fits")
    assert any(issubclass(x.category, ps.StarsimWarning) for x in w)
