"""Autopilot: the core's flight controller from Python, checked against the simulator's own
calls (the CLI's `simulate --io-log`), and its input checks."""

import numpy as np
import pandas as pd
import pytest

import xrudder
from xrudder import XrudderInputError

M_COLS = ["w_mps", "q_radps", "theta_rad", "depth_m", "v_mps", "r_radps", "psi_rad", "p_radps", "phi_rad"]


@pytest.fixture(scope="module")
def gains(root):
    return xrudder.design(xrudder.Scenario.from_file(root / "scenarios/paper-heading.toml")).export()


@pytest.mark.parametrize("controller", ["lqr", "l1ac", "mrac", "pid", "smc"])
def test_replay_of_the_simulators_calls(root, cli, tmp_path, gains, controller):
    f = tmp_path / "g.bin"
    f.write_bytes(gains)
    cli("simulate", "scenarios/paper-heading.toml", "--controller", controller, "--gains", str(f),
        "--io-log", "--out", str(tmp_path))
    io = xrudder.read_csv(tmp_path / f"{controller}.io.csv")
    ap = xrudder.Autopilot(gains, controller)
    assert len(io) > 600
    fins = np.empty((len(io), 4))
    rejected = np.empty(len(io), dtype=bool)
    meas_fins = io[["fin1_meas_rad", "fin2_meas_rad", "fin3_meas_rad", "fin4_meas_rad"]].to_numpy()
    for i, row in enumerate(io.itertuples(index=False)):
        m = np.array([getattr(row, c) for c in M_COLS])
        fm = meas_fins[i] if np.all(np.isfinite(meas_fins[i])) else None
        fins[i], status = ap.update(m, [row.depth_cmd_m, row.heading_cmd_rad], fins_measured_rad=fm)
        rejected[i] = status["measurement_rejected"]
    want = io[["fin1_cmd_rad", "fin2_cmd_rad", "fin3_cmd_rad", "fin4_cmd_rad"]].to_numpy()
    assert np.array_equal(fins.view(np.uint64), want.view(np.uint64))
    assert np.array_equal(rejected, io["measurement_rejected"].to_numpy() != 0)


def test_inputs_are_checked(gains):
    ap = xrudder.Autopilot(gains, "lqr")
    ok = np.zeros(9)
    ok[3] = 5.0
    fins, status = ap.update(ok, [5.0, 0.0])
    assert fins.shape == (4,) and fins.dtype == np.float64
    assert set(status) >= {"measurement_rejected", "allocation_saturated"}
    with pytest.raises(XrudderInputError) as e:
        ap.update(np.zeros(8), [5.0, 0.0])
    assert "shape" in str(e.value)
    with pytest.raises(XrudderInputError):
        ap.update(np.zeros((3, 3)), [5.0, 0.0])
    with pytest.raises(XrudderInputError) as e:
        ap.update(np.array(["a"] * 9), [5.0, 0.0])
    assert "dtype" in str(e.value)
    with pytest.raises(XrudderInputError):
        ap.update(np.zeros(9, dtype=bool), [5.0, 0.0])
    with pytest.raises(XrudderInputError):
        ap.update(np.zeros(9, dtype=complex), [5.0, 0.0])
    with pytest.raises(XrudderInputError):
        ap.update(ok, {"depth_m": 5.0})
    with pytest.raises(XrudderInputError):
        ap.update(ok, [5.0, 0.0], speed_mps="fast")
    d = dict(zip(xrudder.MEASUREMENT_NAMES, ok))
    f2, _ = ap.update(d, {"depth_m": 5.0, "heading_rad": 0.0})
    assert f2.shape == (4,)


def test_non_finite_measurement_is_held(gains):
    ap = xrudder.Autopilot(gains, "lqr")
    m = np.zeros(9)
    m[3] = 5.0
    m[6] = 0.2
    first, s1 = ap.update(m, [5.0, 0.5])
    assert not s1["measurement_rejected"]
    bad = m.copy()
    bad[1] = np.nan
    held, s2 = ap.update(bad, [5.0, 0.5])
    assert s2["measurement_rejected"]
    assert np.array_equal(held, first)
    bad[1] = np.inf
    _, s3 = ap.update(bad, [5.0, 0.5])
    assert s3["measurement_rejected"]
