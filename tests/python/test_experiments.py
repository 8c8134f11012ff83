"""pystarsim.run: every command's folder byte-identical to the command line's, its tables as arrays."""
import glob
import os
import tempfile

import numpy as np
import pytest

import pystarsim as ps
from conftest import folder_files, run_cli

SMALL_CALIBRATION = """[calibrate]
title = "small Table 1"
base = "builtin:hu2017"
replicates = 1
set = ["microstep.positions=40", "microstep.frames_per_position=3"]

[calibrate.optimizer]
global = "direct_l"
global_evaluations = 8
local = "bobyqa"
local_evaluations = 8

[[calibrate.parameter]]
key = "psf.sigma_px"
min = 0.3
max = 0.6

[[calibrate.target]]
name = "0 deg before"
run = "centre_x"
value = 0.0419
rel_sigma = 0.05
"""

# command -> (CLI arguments after the scenario, run() options, scenario file or None)
CASES = {
    "render": ([], {}, None),
    "microstep": ([], {}, None),
    "fieldgrid": ([], {}, None),
    "starmap": (["--frames", "2"], {"frames": 2}, None),
    "attitude": (["--attitudes", "12"], {"attitudes": 12}, None),
    "calibrate": ([], {}, "calibration"),
    "sweep": ([], {}, "scenarios/sweeps/field_angle.toml"),
}


@pytest.mark.parametrize("command", list(CASES))
def test_a_runs_folder_is_byte_identical_to_the_command_lines(cli, tmp_path, source_dir, command):
    args, options, scenario = CASES[command]
    if scenario == "calibration":
        path = tmp_path / "cal.toml"
        path.write_text(SMALL_CALIBRATION)
        scenario = str(path)
    elif scenario:
        scenario = str(source_dir / scenario)
    cli_args = [command] + ([scenario] if scenario else []) + ["--out", tmp_path / "cli", "-q"] + args
    run_cli(cli, *cli_args)
    r = ps.run(command, ps.Scenario.from_file(scenario) if scenario else None, out=tmp_path / "py", **options)
    assert r.out == str(tmp_path / "py")
    a, b = folder_files(tmp_path / "cli"), folder_files(tmp_path / "py")
    assert sorted(a) == sorted(b)
    differ = [k for k in a if a[k] != b[k]]
    assert not differ, "files differ: %s" % differ[:5]
    # every CSV came back as a table, every model as an object
    csvs = {k[:-4] for k in a if k.endswith(".csv")}
    assert set(r.arrays) == csvs
    assert all(k + ".json" in a for k in r.models)
    # the tables from memory hold exactly what the command line wrote, typed, with units
    assert set(r.units) <= csvs and (r.units or command == "render")  # render's truth.csv is read back
    for name, units in r.units.items():
        assert same_as_csv(r.arrays[name], a[name + ".csv"]), name
        assert set(units) == set(r.arrays[name])


def same_as_csv(table, data):
    """True when every cell of `table` (numpy arrays by column) reads as the CSV's text."""
    import csv
    import io
    rows = list(csv.reader(io.StringIO(data.decode())))
    if [list(table)] != rows[:1]:
        return False
    for j, (col, values) in enumerate(table.items()):
        texts = [row[j] for row in rows[1:]]
        if len(texts) != len(values):
            return False
        for text, v in zip(texts, values):
            if values.dtype.kind == "f":
                w = float(text) if text not in ("", "nan") else float("nan")
                if not (v == w or (np.isnan(v) and np.isnan(w))):
                    return False
            elif values.dtype.kind == "i":
                if int(text) != v:
                    return False
            elif str(v) != text:
                return False
    return True


def test_tables_are_dicts_of_typed_arrays_or_data_frames():
    r = ps.run("microstep", tables="numpy")
    m = r.tables["metrics"]
    assert isinstance(m, dict) and isinstance(m["run"], np.ndarray)
    assert m["run"].dtype.kind == "U" and m["std_dx_before_px"].dtype == np.float64
    n = len(m["run"])
    assert all(len(v) == n for v in m.values())
    steps = r.tables["runs/centre_x"]
    assert any(v.dtype == np.int64 for v in steps.values())  # the step index
    assert r.units["runs/centre_x"]["true_x"] == "px" and r.units["metrics"]["run"] == ""
    assert "seed" in r.report.lower() or "Table" in r.report
    pd = pytest.importorskip("pandas")  # the set-up installs python3-pandas: not skipped in CI
    f = ps.run("microstep", tables="pandas").tables["metrics"]
    assert isinstance(f, pd.DataFrame) and list(f.columns) == list(m)
    assert f.attrs["units"] == r.units["metrics"]
    assert np.array_equal(f["std_dx_before_px"].to_numpy(), m["std_dx_before_px"], equal_nan=True)


def test_the_fitted_models_come_back_as_objects(tmp_path):
    r = ps.run("microstep", out=tmp_path / "o")
    poly = r.models["models/x_polynomial"]
    assert isinstance(poly, ps.Model) and poly.method == "polynomial" and poly.domain == "step"
    u = np.linspace(0, 1, 101)
    assert np.array_equal(poly.evaluate(u), ps.Model.load(str(tmp_path / "o/models/x_polynomial.json")).evaluate(u))
    assert isinstance(r.models["models/correction_position"], ps.CorrectionSet)


def test_a_run_without_a_folder_leaves_nothing_behind():
    pattern = os.path.join(tempfile.gettempdir(), "pystarsim-*")
    before = set(glob.glob(pattern))
    r = ps.run("render", formats="fits")
    assert r.out is None and r.images["frame_0000"].shape == (192, 256)
    assert set(glob.glob(pattern)) == before
    with pytest.raises(ps.InputError):
        ps.run("render", ps.Scenario.from_toml("[psf]\nsigma_px = -1\n"))
    assert set(glob.glob(pattern)) == before


def test_bad_runs_raise_and_write_nothing(tmp_path):
    with pytest.raises(ps.InputError, match="sweep: a scenario is required"):
        ps.run("sweep")
    with pytest.raises(ValueError, match="unknown command"):
        ps.run("rendr")
    with pytest.raises(TypeError, match="unexpected option 'attitudes'"):
        ps.run("render", attitudes=3)
    with pytest.raises(ps.InputError, match="formats|--format"):
        ps.run("render", out=tmp_path / "o", formats="fits,tiff")
    with pytest.raises(ps.InputError, match="'microstep.positions'"):
        ps.run("microstep", ps.Scenario.default("microstep").with_set({"microstep.positions": -3}), out=tmp_path / "o")
    assert not (tmp_path / "o").exists()


def test_a_sweep_from_a_dict_runs_and_names_its_points(source_dir):
    sweep = ps.Scenario.from_file(str(source_dir / "scenarios/sweeps/field_angle.toml"))
    r = ps.run("sweep", ps.Scenario.from_dict(sweep.to_dict(), base_dir=str(source_dir / "scenarios/sweeps")))
    ref = ps.run("sweep", sweep)
    assert set(r.arrays) == set(ref.arrays)
    for k in ref.arrays:
        for c in ref.arrays[k]:
            a, b = r.arrays[k][c], ref.arrays[k][c]
            assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f") or (a.dtype.kind == "U" and k != "points")
