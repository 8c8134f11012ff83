"""PSFs, centroiders and compensation models on numpy arrays, against analytic facts and the command line."""
import csv
import json
import math

import numpy as np
import pytest

import pystarsim as ps
from conftest import run_cli


# ---------------------------------------------------------------- PSFs
def test_a_gaussian_psf_has_unit_flux_and_its_peak_density():
    p = ps.Psf({"model": "gaussian", "sigma_px": 1.3})
    assert p.pixels(0.2, -0.1, (41, 41), origin=(-20, -20)).sum() == pytest.approx(1.0, abs=1e-12)
    assert float(p.density(0.0, 0.0)) == pytest.approx(1.0 / (2 * math.pi * 1.3 ** 2), rel=1e-14)
    half = float(p.density(1.3 * math.sqrt(2 * math.log(2)), 0.0))  # FWHM = 2.3548 sigma
    assert half == pytest.approx(0.5 / (2 * math.pi * 1.3 ** 2), rel=1e-12)


def test_the_airy_pattern_has_its_first_zero_at_1_22_lambda_n():
    cam = {"pixel_pitch_um": 5.5, "focal_length_mm": 50.0}
    p = ps.Psf({"model": "airy", "wavelength_nm": 600.0, "aperture_mm": 10.0}, camera=cam)
    r0 = 1.22 * 600e-9 * (50.0 / 10.0) / 5.5e-6  # px (N = f / D = 5)
    r = np.linspace(0.9 * r0, 1.1 * r0, 2001)
    d = p.density(r, 0.0)
    assert abs(r[np.argmin(d)] - r0) < 2e-3 * r0  # 1.2197 lambda N to four digits
    assert d.min() < 1e-5 * float(p.density(0.0, 0.0))


def test_pixel_integration_with_a_fill_factor_keeps_the_aperture_share():
    p = ps.Psf({"sigma_px": 3.0})
    ap = (-0.4, 0.4, -0.5, 0.5)  # fill 0.8 along x
    px = p.pixels(0.0, 0.0, (61, 61), origin=(-30, -30), aperture=ap)
    assert px.sum() == pytest.approx(0.8, rel=2e-3)  # a wide PSF samples the aperture evenly
    assert p.integrate(-50, 50, -50, 50) == pytest.approx(1.0, abs=1e-12)


def test_bad_psf_keys_raise_with_the_key():
    with pytest.raises(ps.InputError, match="'psf.sigma_px'"):
        ps.Psf({"sigma_px": 0.0})
    with pytest.raises(ps.InputError, match="'psf.modle'"):
        ps.Psf({"modle": "airy"})


# ---------------------------------------------------------------- centroiders
def gaussian_image(x, y, sigma=1.2, flux=1e5, shape=(32, 32), background=10.0):
    p = ps.Psf({"sigma_px": sigma})
    return (flux * p.pixels(x, y, shape) + background).astype(np.float32)


@pytest.mark.parametrize("method", ["cog", "gauss_fit"])
def test_centroiders_recover_a_noise_free_star(method):
    img = gaussian_image(15.37, 16.81)
    kwargs = {"background_dn": 10.0} if method == "cog" else {}
    c = ps.Centroider(method, **kwargs)
    r = c.centroid(img)
    assert r.ok and r.describe() == "ok"
    tol = 1e-6 if method == "gauss_fit" else 1e-3  # cog: the truncated tail of a 32 px window
    assert abs(r.x - 15.37) < tol and abs(r.y - 16.81) < tol


def test_an_image_window_reports_full_frame_positions():
    img = gaussian_image(15.37, 16.81)
    c = ps.Centroider("gauss_fit")
    a = c.centroid(img)
    b = c.centroid(img, origin=(1000, 2000))
    assert b.x == pytest.approx(a.x + 1000, abs=1e-9) and b.y == pytest.approx(a.y + 2000, abs=1e-9)
    roi = ps.square_window(1015, 2017, 5)
    assert roi == (1010, 2012, 11, 11)
    assert c.centroid(img, roi=roi, origin=(1000, 2000)).ok


def test_many_centroids_are_the_single_calls():
    img = np.zeros((64, 64), np.float32) + 10
    stars = [(10.2, 12.7), (40.6, 20.1), (30.3, 50.9)]
    for x, y in stars:
        img += gaussian_image(x, y, shape=(64, 64), background=0.0)
    c = ps.Centroider("threshold_cog", threshold_dn=50.0)
    rois = np.array([ps.square_window(int(round(x)), int(round(y)), 4) for x, y in stars])
    many = c.centroid_many(img, rois)
    for i, roi in enumerate(rois):
        one = c.centroid(img, roi=tuple(roi))
        assert many["x"][i] == one.x and many["y"][i] == one.y and many["flags"][i] == one.flags


def test_bad_data_do_not_raise_and_bad_parameters_name_the_key():
    c = ps.Centroider("threshold_cog", threshold_dn=1e9)
    r = c.centroid(np.ones((8, 8)))
    assert not r.ok and "threshold" in r.describe()
    with pytest.raises(ps.ParamError) as e:
        ps.Centroider("cog", bogus=1)
    assert e.value.key == "bogus"
    with pytest.raises(ps.ParamError):
        ps.Centroider("no_such_method")
    with pytest.raises(ValueError, match="2-D"):
        c.centroid(np.ones(8))


def test_the_centroider_json_form_round_trips():
    c = ps.Centroider("windowed_cog", noise={"read_noise_dn": 2.0})
    d = ps.Centroider.from_json(json.dumps(c.params))
    assert d.params == c.params and d.method == "windowed_cog"


def test_centroid_uncertainties_match_the_scatter_of_noisy_frames():
    s = ps.Scenario.from_dict({
        "camera": {"width_px": 21, "height_px": 21, "fov_x_deg": 1.0},
        "psf": {"sigma_px": 1.0},
        "detector": {"read_noise_e": 5.0, "gain_e_per_dn": 1.0, "bias_dn": 100.0, "adc_bits": 16},
        "star": [{"x_px": 10.3, "y_px": 9.8, "electrons": 2.0e4}],
    })
    scene = ps.Scene(s)
    c = ps.Centroider("gauss_fit", noise=scene.noise_model)
    rs = [c.centroid(scene.render(frame=f)) for f in range(300)]
    xs = np.array([r.x for r in rs])
    sig = np.mean([r.sigma_x for r in rs])
    # the scatter's ratio to the predicted sigma: within 3 standard errors of 1 (300 frames: 4.1%)
    assert abs(xs.std(ddof=1) / sig - 1) < 3 * 0.041


# ---------------------------------------------------------------- compensation
def s_curve_run(n=201, step=0.01, amp=0.04, start=10.0):
    truth = start + step * np.arange(n)
    return truth + amp * np.sin(2 * np.pi * truth), truth


def test_the_seeds_polynomial_fits_a_sine_s_curve():
    x, truth = s_curve_run()
    s = ps.analyse(x, truth=truth)
    assert len(s) == 201 and s.mean_dx == pytest.approx(0.01, abs=1e-12)
    assert np.allclose(s.dx, np.diff(x)) and np.allclose(s.ux, ps.subpixel(x))
    m = ps.fit_step_model(s, "polynomial", order=7)
    met = m.metrics(s)["step"]
    # DX against the MEASURED UX is a distorted sine: a 7th-order polynomial leaves 3.6% of it
    assert met["improvement"] > 0.95
    assert ps.fit_step_model(s, "fourier", harmonics=3).metrics(s)["step"]["improvement"] > 0.99
    pos = ps.fit_position_model(s, "fourier", harmonics=3)
    after = pos.correct(x) - truth
    assert np.sqrt(np.mean(after ** 2)) < 0.05 * np.sqrt(np.mean((x - truth) ** 2))
    assert math.isnan(m.metrics(s)["position"]["rms_after_px"])  # a step model has no position figures


def test_models_round_trip_through_json_bit_for_bit():
    x, truth = s_curve_run()
    s = ps.analyse(x, truth=truth)
    for m in (ps.fit_step_model(s), ps.fit_position_model(s, "sine"),
              ps.integrate_step_model(ps.fit_step_model(s, "fourier"))):
        back = ps.Model.from_json(m.to_json())
        u = np.linspace(0, 1, 257)
        assert np.array_equal(back.evaluate(u), m.evaluate(u))
        assert back.method == m.method and back.domain == m.domain


def test_a_correction_set_corrects_as_starsim_compensate(cli, tmp_path):
    x, truth = s_curve_run()
    y, ytruth = s_curve_run(start=20.3, amp=0.03)
    mx = ps.fit_position_model(ps.analyse(x, truth=truth), "polynomial")
    my = ps.fit_position_model(ps.analyse(y, truth=ytruth, axis="y"), "polynomial")
    cs = ps.CorrectionSet(x=mx, y=my)
    (tmp_path / "set.json").write_text(cs.to_json())
    rng = np.random.default_rng(1)
    px, py = rng.uniform(0, 100, 50), rng.uniform(0, 100, 50)
    with open(tmp_path / "c.csv", "w") as f:
        f.write("x,y\n")
        for a, b in zip(px, py):
            f.write("%r,%r\n" % (float(a), float(b)))
    _, out, _ = run_cli(cli, "compensate", tmp_path / "set.json", tmp_path / "c.csv")
    rows = [l.split(",") for l in out.splitlines() if l and not l.startswith("#")]
    header = rows[0]
    ix, iy = header.index("x_corrected"), header.index("y_corrected")
    cx, cy = cs.apply(px, py)
    assert np.array_equal(cx, np.array([float(r[ix]) for r in rows[1:]]))
    assert np.array_equal(cy, np.array([float(r[iy]) for r in rows[1:]]))
    assert np.array_equal(ps.CorrectionSet.load(str(tmp_path / "set.json")).apply(px, py)[0], cx)


def test_bad_series_and_models_raise_param_errors():
    with pytest.raises(ps.ParamError):
        ps.analyse([1.0, 2.0])  # fewer than 3 positions
    with pytest.raises(ps.ParamError):
        ps.analyse([1.0, 2.0, 3.0], axis="z")
    x, truth = s_curve_run()
    with pytest.raises(ps.ParamError):
        ps.fit_step_model(ps.analyse(x, truth=truth), "polynomial", order=99)
    with pytest.raises(ps.ParamError):
        ps.fit_position_model(ps.analyse(x), "sine")  # no truth


# ---------------------------------------------------------------- extraction
def test_extraction_on_an_array_gives_starsim_extracts_sources(cli, tmp_path):
    from astropy.io import fits
    run_cli(cli, "starmap", "--out", tmp_path / "map", "--frames", 1, "--format", "fits", "-q")
    run_cli(cli, "extract", tmp_path / "map/frame_0000.fits", "--out", tmp_path / "ex", "-q")
    with fits.open(tmp_path / "map/frame_0000.fits") as h:
        img, hdr = h[0].data.astype(np.float32), h[0].header
    src = ps.extract(img, gain_e_per_dn=hdr["GAIN"], saturation_dn=hdr["SATURATE"])
    with open(tmp_path / "ex/frame_0000.sources.csv", newline="") as f:
        header, *rows = list(csv.reader(f))
    assert len(rows) == len(src["x"]) > 10
    # Every column of sources.csv, in its order, with its values.
    assert list(src) == header
    for col in header:
        cells = [r[header.index(col)] for r in rows]
        if col == "flags_text":
            assert src[col] == cells
        elif src[col].dtype == np.int64:
            assert np.array_equal(src[col], [int(c) for c in cells]), col
        else:
            assert src[col].dtype == np.float64, col
            assert np.array_equal(src[col], [float(c) if c else np.nan for c in cells], equal_nan=True), col
    with pytest.raises(ps.ParamError):
        ps.extract(img, k_sigma=-1.0)


def test_compensation_methods_are_the_table_the_cli_validates(cli, tmp_path):
    methods = ps.compensation_methods()
    names = [m["name"] for m in methods]
    assert names[:3] == ["polynomial", "sine", "fourier"] and len(set(names)) == len(names)
    assert {m["name"]: m["domain"] for m in methods}["polynomial"] == "step"
    assert all(m["metric"] == ("std_dx" if m["domain"] == "step" else "sigma_error") for m in methods)
    assert {m["name"] for m in methods if m["domain"] == "position"} >= {"integrated", "position", "fourier2d"}
    assert [m["name"] for m in methods if not m["field_grid"]] == ["integrated"]
    # The command line refuses a name outside the table, listing exactly the table.
    rc, _, err = run_cli(cli, "microstep", "--out", tmp_path / "m", "--set", "compensation.methods=[\"spline\"]",
                         check=False)
    assert rc == 2 and ("is not one of " + ", ".join(names)) in err
