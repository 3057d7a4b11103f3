"""Without pandas the tables are dicts of numpy arrays (pandas is hidden by monkeypatching
the module's reference to it)."""

import numpy as np
import pandas as pd

import xrudder


def test_dicts_of_arrays_without_pandas(root, monkeypatch):
    scn = xrudder.Scenario.from_file(root / "scenarios/paper-heading.toml")
    with_pd = xrudder.simulate(scn, "lqr").data
    monkeypatch.setattr(xrudder, "_pd", None)
    run = xrudder.simulate(scn, "lqr")
    assert isinstance(run.data, dict)
    assert list(run.data) == list(with_pd.columns)
    for c, v in run.data.items():
        assert isinstance(v, np.ndarray) and v.dtype == np.float64
        assert np.array_equal(v.view(np.uint64), with_pd[c].to_numpy().view(np.uint64)), c
    mc = xrudder.montecarlo(scn, runs=2, controllers=["lqr"])
    assert isinstance(mc.runs, dict)
    assert mc.runs["seed"].tolist() == [1.0, 2.0]
    cmp = xrudder.compare(scn, ["lqr"])
    assert isinstance(cmp.metrics, dict) and "lqr" in cmp.metrics


def test_progress_of_montecarlo_and_gains_path(root, tmp_path):
    scn = xrudder.Scenario.from_file(root / "scenarios/lake-heading.toml")
    seen = []
    mc = xrudder.montecarlo(scn, runs=6, controllers=["lqr", "l1ac"], threads=1,
                            progress=lambda d, t: seen.append((d, t)))
    assert len(mc.runs) == 12
    assert seen and all(t == 12 for _, t in seen)
    f = tmp_path / "g.bin"
    f.write_bytes(xrudder.design(scn).export())
    ap = xrudder.Autopilot(str(f), "l1ac")
    assert ap.controller == "l1ac"
    assert isinstance(pd.__version__, str)
