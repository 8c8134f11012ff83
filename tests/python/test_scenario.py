"""Scenarios from TOML text, files and dicts: the command line's validation and messages."""
import pathlib

import pytest

import pystarsim as ps
from conftest import run_cli

GOOD = """
[scene]
exposure_s = 0.05
seed = 3
[camera]
width_px = 48
height_px = 40
fov_x_deg = 1.0
[psf]
sigma_px = 0.8
[detector]
read_noise_e = 3.0
adc_bits = 12
[[star]]
x_px = 20.3
y_px = 18.6
electrons = 20000
"""

# (description, text replacing a line of GOOD or appended, substrings of the message)
BAD = [
    ("an unknown key, with its suggestion", GOOD.replace("sigma_px = 0.8", "sigma_pix = 0.8"), ["'psf.sigma_pix'"]),
    ("a negative PSF width", GOOD.replace("sigma_px = 0.8", "sigma_px = -0.8"), ["'psf.sigma_px'"]),
    ("a wrong type", GOOD.replace("adc_bits = 12", 'adc_bits = "twelve"'), ["'detector.adc_bits'"]),
    ("an out-of-range integer", GOOD.replace("width_px = 48", "width_px = 0"), ["'camera.width_px'"]),
    ("an unknown section", GOOD + "\n[detectr]\nfill_x = 0.5\n", ["detectr"]),
    ("malformed TOML", GOOD + "\n[psf\n", [":"]),
    ("a star without a position", GOOD.replace("x_px = 20.3\ny_px = 18.6\n", ""), ["star"]),
]


def message(cli, tmp_path, text):
    f = tmp_path / "s.toml"
    f.write_text(text)
    code, _, err = run_cli(cli, "render", f, "--out", tmp_path / "out", check=False)
    assert code == 2, err
    assert not (tmp_path / "out").exists()
    line = err.strip()
    assert line.startswith("starsim: error: ") and "\n" not in line
    return f, line[len("starsim: error: "):]


@pytest.mark.parametrize("what,text,expect", BAD, ids=[b[0] for b in BAD])
def test_a_bad_file_raises_input_error_with_the_command_lines_message(cli, tmp_path, what, text, expect):
    f, cli_message = message(cli, tmp_path, text)
    with pytest.raises(ps.InputError) as e:
        ps.Scene(ps.Scenario.from_file(str(f)))
    assert str(e.value) == cli_message
    for s in expect:
        assert s in str(e.value)
    assert str(f) in str(e.value)  # names the file


@pytest.mark.parametrize("what,text,expect", BAD, ids=[b[0] for b in BAD])
def test_bad_toml_text_names_its_source_and_the_same_key(cli, tmp_path, what, text, expect):
    _, cli_message = message(cli, tmp_path, text)
    with pytest.raises(ps.InputError) as e:
        ps.Scene(ps.Scenario.from_toml(text, name="mine.toml"))
    assert str(e.value) == cli_message.replace(str(tmp_path / "s.toml"), "mine.toml")


def test_a_dict_gives_the_same_scenario_as_its_toml(tmp_path):
    d = ps.Scenario.from_toml(GOOD).to_dict()
    a = ps.Scene(ps.Scenario.from_toml(GOOD)).render()
    b = ps.Scene(ps.Scenario.from_dict(d)).render()
    assert (a == b).all()
    assert d["star"][0]["electrons"] == 20000 and d["psf"]["sigma_px"] == 0.8


def test_bad_dicts_name_the_key():
    with pytest.raises(ps.InputError, match=r"<dict>:\d+: key 'psf.sigma_px'"):
        ps.Scene(ps.Scenario.from_dict({"camera": {"fov_x_deg": 1.0}, "psf": {"sigma_px": -1.0}}))
    with pytest.raises(ps.InputError, match=r"<dict>: key 'psf.sigma_px': a value of type object"):
        ps.Scenario.from_dict({"psf": {"sigma_px": object()}})
    with pytest.raises(ps.InputError, match="'detector.fill_xx'"):
        ps.Scene(ps.Scenario.from_dict({"camera": {"fov_x_deg": 1.0}, "detector": {"fill_xx": 0.5}}))


def test_overrides_are_validated_as_the_command_lines_set(cli, tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(GOOD)
    code, _, err = run_cli(cli, "render", f, "--out", tmp_path / "o", "--set", "psf.sigma_px=-2", check=False)
    assert code == 2
    with pytest.raises(ps.InputError) as e:
        ps.Scene(ps.Scenario.from_file(str(f)).with_set({"psf.sigma_px": -2}))
    assert str(e.value) == err.strip()[len("starsim: error: "):]
    with pytest.raises(ps.InputError, match="star\\[5\\]"):
        ps.Scene(ps.Scenario.from_toml(GOOD).with_set({"star[5].electrons": 1.0}))


def test_overrides_change_the_scenario_and_leave_the_original():
    base = ps.Scenario.from_toml(GOOD)
    wide = base.with_set({"psf.sigma_px": 2.0, "star[0].x_px": 10.0}, unset=["detector.read_noise_e"])
    assert wide.overrides == ["--unset detector.read_noise_e", "--set psf.sigma_px=2.0", "--set star[0].x_px=10.0"]
    assert base.overrides == []
    d = wide.to_dict()
    assert d["psf"]["sigma_px"] == 2.0 and d["star"][0]["x_px"] == 10.0 and "read_noise_e" not in d["detector"]
    assert ps.Scene(wide).stars["x_px"][0] == 10.0
    # a str value stays a string, even one that looks like a number
    assert ps.Scenario.from_toml(GOOD).with_set({"psf.model": "airy"}).to_dict()["psf"]["model"] == "airy"


def test_a_missing_file_is_an_input_error_naming_it(tmp_path):
    with pytest.raises(ps.InputError, match="nothere.toml"):
        ps.Scenario.from_file(str(tmp_path / "nothere.toml"))


def test_the_embedded_defaults_are_the_command_lines(cli):
    for command in ("render", "microstep", "fieldgrid", "starmap", "attitude"):
        _, out, _ = run_cli(cli, command, "--print-default")
        assert ps.Scenario.default(command).text == out
    with pytest.raises(ValueError, match="no embedded scenario"):
        ps.Scenario.default("sweep")


def test_relative_paths_resolve_against_the_files_folder(source_dir):
    lab = source_dir / "scenarios/examples/lab/lab.toml"
    s = ps.Scenario.from_file(str(lab))
    assert pathlib.Path(s.base_dir) == lab.parent


def test_a_scenario_names_a_built_in_sensor_and_lists_what_it_changes():
    names = [s["name"] for s in ps.sensors()]
    assert "builtin:hu2017" in names
    hu = next(s for s in ps.sensors() if s["name"] == "builtin:hu2017")
    assert "Hu 2017" in hu["description"] and "[detector]" in hu["toml"]
    for command in ("microstep", "fieldgrid", "attitude"):
        assert ps.Scenario.default(command).sensor["name"] == "builtin:hu2017", command
    s = ps.Scenario.default("microstep").with_set({"detector.read_noise_e": 50.0})
    assert s.sensor["changes"] == ["detector.read_noise_e = 50.0 (sensor: 30.0)"]
    assert s.to_dict()["psf"]["sigma_px"] == 0.4724  # the merged document holds the sensor's keys
    own = ps.Scenario.from_toml(GOOD)
    assert own.sensor["name"] == "" and "no `sensor` key" in own.sensor["summary"]


def test_an_unknown_sensor_is_an_input_error_at_the_sensor_key():
    s = ps.Scenario.from_toml('sensor = "builtin:nope"\n' + GOOD, name="s.toml")
    with pytest.raises(ps.InputError, match=r"s.toml:1: key 'sensor': 'builtin:nope' is not a built-in sensor"):
        ps.Scene(s)


def test_one_gain_convention_electrons_per_dn_across_the_module():
    scene = ps.Scene(ps.Scenario.from_toml(GOOD.replace("adc_bits = 12", "adc_bits = 12\ngain_e_per_dn = 4.0")))
    noise = scene.noise_model
    assert noise["gain_e_per_dn"] == 4.0 and "gain_dn_per_e" not in noise
    assert scene.detector.noise_model["gain_e_per_dn"] == 4.0
    c = ps.Centroider("cog", noise=noise)  # the centroiders take the same key
    assert c is not None
    with pytest.raises(ps.ParamError, match="gain_e_per_dn"):
        ps.Centroider("cog", noise={**noise, "gain_e_per_dn": 0.0})
