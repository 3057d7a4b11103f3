"""The module's results equal the CLI's files for the same inputs, bit for bit."""

import numpy as np
import pandas as pd
import pytest

import xrudder


def bits(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64)).view(np.uint64)


@pytest.mark.parametrize("controller", ["l1ac", "lqr", "mrac"])
def test_simulate_dataframe_equals_cli_csv(root, cli, tmp_path, controller):
    cli("simulate", "scenarios/paper-heading.toml", "--controller", controller, "--out", str(tmp_path))
    # float64 for every column: "0"/"-0" columns would be read as int64, losing -0.0.
    csv = xrudder.read_csv(tmp_path / f"{controller}.csv", dtype="float64")
    run = xrudder.simulate(xrudder.Scenario.from_file(root / "scenarios/paper-heading.toml"), controller)
    df = run.data
    assert list(df.columns) == list(csv.columns)
    assert len(df) == len(csv) == 601
    for c in csv.columns:
        # The same float64 bits in every cell (-0.0 included).
        assert np.array_equal(bits(df[c]), bits(csv[c])), c
    assert run.summary["status"] == {"status": "completed"}
    assert not run.failed


def test_simulate_with_exported_gains_equals_cli(root, cli, tmp_path):
    """A scenario's export flown by the module equals `simulate --gains FILE`."""
    scn = xrudder.Scenario.from_file(root / "scenarios/lake-heading.toml")
    gains = xrudder.design(scn).export()
    f = tmp_path / "gains.bin"
    f.write_bytes(gains)
    cli("simulate", "scenarios/lake-heading.toml", "--controller", "l1ac", "--gains", str(f), "--out", str(tmp_path))
    csv = xrudder.read_csv(tmp_path / "l1ac.csv", dtype="float64")
    df = xrudder.simulate(scn, "l1ac", gains=f).data
    assert len(df) == len(csv)
    for c in csv.columns:
        assert np.array_equal(bits(df[c]), bits(csv[c])), c


@pytest.mark.parametrize("preset", [None, "paper-literal"])
def test_design_export_equals_cli_export(root, cli, tmp_path, preset):
    f = tmp_path / "g.bin"
    extra = [] if preset is None else ["--preset", preset]
    cli("design", "vehicles/paper-xrudder.toml", "--control-dt", "0.05", *extra, "--export", str(f))
    v = xrudder.Vehicle.from_file(root / "vehicles/paper-xrudder.toml", preset=preset)
    assert xrudder.design(v, control_dt=0.05).export() == f.read_bytes()


def test_design_scenario_export_equals_cli(root, cli, tmp_path):
    f = tmp_path / "g.bin"
    cli("design", "--scenario", "scenarios/lake-heading.toml", "--export", str(f))
    s = xrudder.Scenario.from_file(root / "scenarios/lake-heading.toml")
    assert xrudder.design(s).export() == f.read_bytes()
    assert xrudder.design(s.vehicle, control_dt=s.control_dt_s).lqr["vertical"]["K"].shape == (1, 4)


def test_montecarlo_equals_cli(root, cli, tmp_path):
    cli("montecarlo", "scenarios/lake-heading.toml", "--runs", "4", "--seed", "3",
        "--controllers", "lqr,l1ac", "--threads", "2", "--out", str(tmp_path))
    scn = xrudder.Scenario.from_file(root / "scenarios/lake-heading.toml")
    mc = xrudder.montecarlo(scn, runs=4, seed=3, controllers=["lqr", "l1ac"], threads=1)
    assert mc.runs_csv == (tmp_path / "montecarlo.csv").read_text()
    assert mc.summary_csv == (tmp_path / "montecarlo-summary.csv").read_text()
    csv = xrudder.read_csv(tmp_path / "montecarlo.csv")
    pd.testing.assert_frame_equal(mc.runs, csv, check_exact=True)
    assert len(mc.runs) == 8


def test_compare_runs_equal_simulate(root):
    scn = xrudder.Scenario.from_file(root / "scenarios/paper-heading.toml")
    cmp = xrudder.compare(scn, ["lqr", "l1ac"])
    assert list(cmp.runs) == ["lqr", "l1ac"]
    assert cmp.refused == {}
    for name, run in cmp.runs.items():
        alone = xrudder.simulate(scn, name)
        pd.testing.assert_frame_equal(run.data, alone.data, check_exact=True)
        assert run.metrics == pytest.approx(alone.metrics, nan_ok=True, rel=0, abs=0)
    assert list(cmp.metrics.index) == ["lqr", "l1ac"]
    assert "heading_overshoot_deg" in cmp.metrics.columns


def test_campaign_equals_cli_runs_csv(root, cli, tmp_path):
    cli("campaign", "campaigns/smoke.toml", "--out", str(tmp_path), "--force")
    c = xrudder.campaign(root / "campaigns/smoke.toml", threads=2)
    want = (tmp_path / "runs.csv").read_text()
    assert c.runs_csv == want
    assert len(c.runs) == want.count("\n") - 1 > 10
