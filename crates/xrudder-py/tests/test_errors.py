"""Bad files and bad arguments raise the package's exceptions, with file, key and reason."""

import numpy as np
import pytest

import xrudder
from xrudder import XrudderError, XrudderInputError


def test_missing_vehicle_file(tmp_path):
    with pytest.raises(XrudderInputError) as e:
        xrudder.Vehicle.from_file(tmp_path / "nope.toml")
    assert e.value.file == str(tmp_path / "nope.toml")
    assert "cannot read" in str(e.value)


def test_bad_toml(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("name = [unclosed\n")
    with pytest.raises(XrudderInputError) as e:
        xrudder.Scenario.from_file(f)
    assert e.value.file == str(f)
    assert isinstance(e.value, ValueError) and isinstance(e.value, XrudderError)


def test_bad_value_names_the_key(root, tmp_path):
    text = (root / "scenarios/paper-heading.toml").read_text()
    f = tmp_path / "s.toml"
    f.write_text(text.replace('vehicle = "../vehicles/paper-xrudder.toml"',
                              f'vehicle = "{root}/vehicles/paper-xrudder.toml"')
                 .replace("control_dt_s = 0.1", "control_dt_s = -0.1"))
    with pytest.raises(XrudderInputError) as e:
        xrudder.Scenario.from_file(f)
    assert e.value.file == str(f)
    assert e.value.key == "control_dt_s"
    assert e.value.reason


def test_override_unknown_key_and_bad_value(root):
    p = root / "scenarios/paper-heading.toml"
    with pytest.raises(XrudderInputError) as e:
        xrudder.Scenario.from_file(p, {"environment.nope": 0.3})
    assert e.value.key == "environment.nope"
    assert e.value.file == str(p)
    with pytest.raises(XrudderInputError) as e:
        xrudder.Scenario.from_file(p, {"duration_s": -5.0})
    assert e.value.key == "duration_s"
    with pytest.raises(XrudderInputError):
        xrudder.Scenario.from_file(p, {"duration_s": object()})
    with pytest.raises(XrudderInputError):
        xrudder.Scenario.from_file(p, {"name.x": 1})  # name is a string, not a table


def test_override_changes_the_run(root):
    p = root / "scenarios/paper-heading.toml"
    base = xrudder.simulate(xrudder.Scenario.from_file(p), "lqr").data
    s = xrudder.Scenario.from_file(p, {"environment.current_speed_mps": 0.3, "duration_s": 30.0})
    assert s.duration_s == 30.0
    run = xrudder.simulate(s, "lqr").data
    assert len(run) == 301
    assert not np.array_equal(run["y_m"].to_numpy(), base["y_m"].to_numpy()[:301])


def test_bad_arguments(root):
    s = xrudder.Scenario.from_file(root / "scenarios/paper-heading.toml")
    with pytest.raises(XrudderInputError) as e:
        xrudder.simulate(s, "nope")
    assert e.value.key == "controller" and "lqr" in e.value.reason
    with pytest.raises(XrudderInputError):
        xrudder.compare(s, ["lqr", "lqr"])
    with pytest.raises(XrudderInputError):
        xrudder.montecarlo(s, runs=0)
    with pytest.raises(XrudderInputError):
        xrudder.simulate("scenarios/paper-heading.toml")
    v = xrudder.Vehicle.from_file(root / "vehicles/paper-xrudder.toml")
    with pytest.raises(XrudderInputError) as e:
        xrudder.design(v, control_dt=0.0)
    assert e.value.key == "control_dt"
    with pytest.raises(XrudderInputError):
        xrudder.design(v, lqr_design="nope")


def test_bad_gains(root):
    v = xrudder.Vehicle.from_file(root / "vehicles/paper-xrudder.toml")
    good = xrudder.design(v).export()
    with pytest.raises(XrudderInputError) as e:
        xrudder.Autopilot(b"not a gains file")
    assert e.value.key == "header"
    bad = bytearray(good)
    bad[len(bad) // 2] ^= 0xFF  # the checksum catches it
    with pytest.raises(XrudderInputError) as e:
        xrudder.Autopilot(bytes(bad))
    assert e.value.key == "header", e.value
    with pytest.raises(XrudderInputError):
        xrudder.Autopilot(good, "nope")
    with pytest.raises(XrudderInputError):
        xrudder.Autopilot(12345)
    # Gains of another control period refused for a scenario.
    g2 = xrudder.design(v, control_dt=0.05).export()
    s = xrudder.Scenario.from_file(root / "scenarios/paper-heading.toml")
    with pytest.raises(XrudderInputError) as e:
        xrudder.simulate(s, "lqr", gains=g2)
    assert e.value.key == "gains"
