"""The designs against python-control on the module's own plane models.

control.lqr (continuous CARE, SLICOT's SB02MD through slycot or scipy's solve_continuous_are)
and control.dlqr (DARE) solve the Riccati equations independently of xrudder's matrix-sign /
doubling solvers; the ZOH is scipy's matrix exponential of [[A, B], [0, 0]] T (Van Loan,
"Computing integrals involving the matrix exponential", 1978), not xrudder's.
"""

import control
import numpy as np
import pytest
import scipy.linalg

import xrudder

PLANES = ["vertical", "horizontal", "roll"]


def zoh(a, b, t):
    n, m = a.shape[0], b.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a
    big[:n, n:] = b
    e = scipy.linalg.expm(big * t)
    return e[:n, :n], e[:n, n:]


def rel(x, y):
    return np.max(np.abs(np.asarray(x) - np.asarray(y))) / max(1.0, np.max(np.abs(y)))


@pytest.fixture(scope="module")
def vehicle(root):
    return xrudder.Vehicle.from_file(root / "vehicles/paper-xrudder.toml", preset="paper-corrected")


def test_linearise_is_the_design_model(vehicle):
    d = xrudder.design(vehicle, control_dt=0.1, lqr_design="continuous")
    pm = vehicle.linearise()
    for p in PLANES:
        assert np.array_equal(pm[p].A, d.lqr[p]["A"])
        assert np.array_equal(pm[p].B, d.lqr[p]["B"])
        sys = control.ss(pm[p].A, pm[p].B, np.eye(len(pm[p].states)), 0)
        assert sys.nstates == len(pm[p].states)


@pytest.mark.parametrize("plane", PLANES)
def test_continuous_lqr_equals_control_lqr(vehicle, plane):
    d = xrudder.design(vehicle, control_dt=0.1, lqr_design="continuous").lqr[plane]
    assert d["lqr_design"] == "continuous"
    pm = vehicle.linearise()[plane]
    k, s, e = control.lqr(pm.A, pm.B, d["Q"], np.array([[d["R"]]]))
    # Measured (relative to max(1, |entry|max)): K 6.1e-15, S 4.9e-15, E 1.3e-15 at most
    # over the three planes; bound 1e-13 (16x the largest), far inside the 1e-9.
    assert rel(d["K"], k) < 1e-13
    assert rel(d["S"], s) < 1e-13
    ours = np.sort_complex(d["closed_loop_eigenvalues"])
    theirs = np.sort_complex(np.asarray(e, dtype=complex))
    assert rel(ours, theirs) < 2e-14


@pytest.mark.parametrize("plane", PLANES)
def test_sampled_lqr_equals_control_dlqr_on_zoh(root, plane):
    # The flown period: the scenario's control_dt_s (0.1 s), the default sampled design.
    scn = xrudder.Scenario.from_file(root / "scenarios/paper-heading.toml")
    t = scn.control_dt_s
    d = xrudder.design(scn).lqr[plane]
    assert d["lqr_design"] == "sampled" and d["period_s"] == t
    ad, bd = zoh(d["A"], d["B"], t)
    k, s, e = control.dlqr(ad, bd, d["Q"], np.array([[d["R"]]]))
    # Measured: K 7.5e-15, S 8.8e-15 at most over the three planes; bound 1e-13 (11x).
    assert rel(d["K"], k) < 1e-13
    assert rel(d["S"], s) < 1e-13
    # The design reports the continuous A − B K of the sampled gain; its sampled loop's
    # spectral radius is dlqr's closed loop's.
    # Measured: 4.4e-16 apart.
    assert d["sampled_spectral_radius"] == pytest.approx(np.max(np.abs(e)), abs=1e-14)
    # The eigenvalues of the A − B K it reports, against numpy's of the same matrix
    # (measured 7.1e-16 apart).
    cont = np.sort_complex(np.linalg.eigvals(d["A"] - d["B"] @ d["K"]))
    assert rel(np.sort_complex(d["closed_loop_eigenvalues"]), cont) < 1e-14


def test_design_has_l1_mrac_and_margins(vehicle):
    d = xrudder.design(vehicle, control_dt=0.1)
    assert d.l1ac["vertical"]["A_m"].shape == (4, 4)
    assert d.mrac["horizontal"]["P"].shape == (3, 3)
    m = d.margins["lqr"]["vertical"]
    assert m["gain_db"] > 0 and m["phase_deg"] > 0
    data, names, refused = d.export_info()
    assert data[:4] and "lqr" in names and "l1ac" in names
