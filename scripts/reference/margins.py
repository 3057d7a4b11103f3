#!/usr/bin/env python3
"""Reference margins of sampled state-feedback loops for crates/xrudder/tests/margins.rs.

Each case is a plane model x' = A x + B u with a state feedback u = -K x, sampled with a
zero-order hold at T (scipy.signal.cont2discrete), so the loop broken at the input is
L(z) = K (zI - Phi)^-1 Gamma and the closed loop is 1/(1 + L). For the two Table-1 models of
the paper (literal preset, the matrices of crates/xrudder/src/design/lqr.rs's tests) K is
python-control's continuous `lqr` with Bryson weights; the other cases have K given.

Computed with python-control (not with xrudder's code):
- `control.stability_margins(L, returnall=True, method="poly")`: every gain margin (phase crossover) and
  phase margin (gain crossover) with its frequency, each interior crossover polished by
  scipy's brentq on the state-space response (below), plus the crossover at the Nyquist
  frequency that it leaves out (see below). From them: the upward margin (smallest
  factor > 1), the downward one (largest factor < 1), python-control's own choice (`gm`,
  `pm` of returnall=False), and the delay margin min over crossovers of
  (PM mod 360 deg, in rad) / w_c.
- `control.disk_margins(L, omega, skew=0)` on 400,000 frequencies up to pi/T: the balanced
  disk margin alpha (grid minimum) and its gain/phase ranges; and alpha refined by
  scipy's bounded minimize_scalar of 2|1+L|/|1-L| around the grid minimum (`alpha_refined`).

Run: python3 scripts/reference/margins.py  (writes crates/xrudder/tests/data/margins_reference.json;
see scripts/reference/README.md for the versions used)
"""
import json
import math
import os
import sys

import numpy as np
import scipy
import scipy.optimize
import scipy.signal
import control

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "..", "crates", "xrudder", "tests", "data", "margins_reference.json")

deg = math.radians
VERT_A = [[-0.4726, 0.3474, 0.0482, 0.0],
          [0.5906, -0.4762, -1.7362, 0.0],
          [0.0, 1.0, 0.0, 0.0],
          [1.0, 0.0, -1.543, 0.0]]
VERT_B = [[-0.2032], [-0.1143], [0.0], [0.0]]
VERT_MAX = [1.0, 1.0, deg(20.0), 0.5]
HOR_A = [[-0.4726, -0.3642, 0.0],
         [0.5906, -0.4818, 0.0],
         [0.0, 1.0, 0.0]]
HOR_B = [[-0.3374], [-4.7209], [0.0]]
HOR_MAX = [0.2, 0.2, deg(30.0)]
U_MAX = deg(25.0)


def bryson(maxima):
    return np.diag([1.0 / (v * v) for v in maxima])


def lqr_gain(a, b, maxima):
    k, _, _ = control.lqr(np.array(a), np.array(b), bryson(maxima), np.array([[1.0 / U_MAX ** 2]]))
    return np.asarray(k)


def loop_response(phi, gamma, k, z):
    n = phi.shape[0]
    return complex((k @ np.linalg.solve(z * np.eye(n) - phi, gamma))[0, 0])


def case(name, a, b, k, t):
    a = np.array(a, dtype=float)
    b = np.array(b, dtype=float)
    k = np.array(k, dtype=float).reshape(1, -1)
    phi, gamma, _, _, _ = scipy.signal.cont2discrete((a, b, k, np.zeros((1, 1))), t, method="zoh")
    L = control.ss(phi, gamma, k, np.zeros((1, 1)), dt=t)
    cl = np.linalg.eigvals(phi - gamma @ k)
    assert max(abs(cl)) < 1.0, f"{name}: closed loop unstable"
    gm_all, pm_all, _, wpc_all, wgc_all, _ = control.stability_margins(L, returnall=True, method="poly")
    gm, pm, _, wpc, wgc, _ = control.stability_margins(L, method="poly")
    raw = {"gain": [[float(g), float(w)] for g, w in zip(np.atleast_1d(gm_all), np.atleast_1d(wpc_all))],
           "phase": [[float(p), float(w)] for p, w in zip(np.atleast_1d(pm_all), np.atleast_1d(wgc_all))]}
    # The "poly" method roots a polynomial in z, which loses digits when poles crowd z = 1
    # (table1-vertical at T = 0.1: |L| = 0.99964 at its crossover). Each interior crossover
    # it finds is polished by scipy's brentq on the state-space response within +-10 %.
    resp = lambda w: loop_response(phi, gamma, k, np.exp(1j * w * t))
    polish = lambda f, w: scipy.optimize.brentq(f, 0.9 * w, min(1.1 * w, math.pi / t), xtol=1e-15, rtol=1e-15)
    gm_all = [g if (w == 0 or w >= math.pi / t) else -1.0 / resp(polish(lambda v: resp(v).imag, w)).real
              for g, w in zip(np.atleast_1d(gm_all), np.atleast_1d(wpc_all))]
    wpc_all = [w if (w == 0 or w >= math.pi / t) else polish(lambda v: resp(v).imag, w)
               for w in np.atleast_1d(wpc_all)]
    wgc_all = [polish(lambda v: abs(resp(v)) - 1.0, w) for w in np.atleast_1d(wgc_all)]
    pm_all = [float(np.remainder(np.angle(resp(w), deg=True), 360.0) - 180.0) for w in wgc_all]
    if np.isfinite(pm):
        pm = min(pm_all, key=abs)
        wgc = wgc_all[pm_all.index(pm)]
    # python-control 0.10.2 (method "poly") does not report the phase crossover at the
    # Nyquist frequency, z = -1, where a sampled loop is always real. Added here when L(-1)
    # is negative, and checked: with the gain scaled by -1/L(-1) the closed loop has a pole
    # at z = -1.
    l_nyq = loop_response(phi, gamma, k, -1.0).real
    nyquist_added = False
    if l_nyq < 0:
        f = -1.0 / l_nyq
        assert min(abs(np.linalg.eigvals(phi - f * gamma @ k) + 1.0)) < 1e-9, name
        gm_all.append(f)
        wpc_all.append(math.pi / t)
        nyquist_added = True
    up = [(g, w) for g, w in zip(gm_all, wpc_all) if g > 1.0 and np.isfinite(g)]
    # python-control reports the integrator's pole at z = 1 (omega = 0) of a type-1 loop as
    # a phase crossover with GM ~ 1e-11 (L(1) evaluated as a huge real number): it is a pole,
    # not a crossing (the gain would have to go to zero), so factors below 1e-6 are dropped.
    lo = [(g, w) for g, w in zip(gm_all, wpc_all) if 1e-6 < g < 1.0]
    upper = min(up) if up else None
    lower = max(lo) if lo else None
    kept = [c for c in (upper, lower) if c is not None]
    # python-control's rule for the single gain margin: the factor nearest to 1 in log.
    nearest = min(kept, key=lambda c: abs(math.log(c[0]))) if kept else None
    delays = [(math.radians(p % 360.0) / w, w) for p, w in zip(pm_all, wgc_all) if w > 0]
    delay = min(delays) if delays else None
    nyq = math.pi / t
    omega = np.concatenate([np.logspace(math.log10(nyq) - 7, math.log10(nyq), 200000, endpoint=False),
                            np.linspace(nyq * 1e-3, nyq, 200000)])
    omega = np.sort(omega)
    dm, dgm, dpm = control.disk_margins(L, omega, skew=0.0)
    alpha_grid = [2.0 * abs(1 + v) / abs(1 - v)
                  for v in (loop_response(phi, gamma, k, np.exp(1j * w * t)) for w in omega[::50])]
    i = int(np.argmin(alpha_grid))
    w_lo = omega[max(0, 50 * i - 50)]
    w_hi = omega[min(len(omega) - 1, 50 * i + 50)]

    def alpha(w):
        v = loop_response(phi, gamma, k, np.exp(1j * w * t))
        return 2.0 * abs(1 + v) / abs(1 - v)

    res = scipy.optimize.minimize_scalar(alpha, bounds=(w_lo, w_hi), method="bounded",
                                         options={"xatol": 1e-12 * w_hi})
    refined = min(res.fun, alpha(nyq))
    w_ref = res.x if res.fun <= alpha(nyq) else nyq
    db = lambda g: 20.0 * math.log10(g)
    return {
        "name": name,
        "A": a.tolist(), "B": b.tolist(), "K": k.tolist(), "T": t,
        "closed_loop_spectral_radius": float(max(abs(cl))),
        "gain_margins_all": [[float(g), float(w)] for g, w in zip(gm_all, wpc_all)],
        "phase_margins_all": [[float(p), float(w)] for p, w in zip(pm_all, wgc_all)],
        "python_control_raw": raw,
        "nyquist_crossing_added": nyquist_added,
        "python_control_gm": None if not np.isfinite(gm) else float(gm),
        "gain_db": None if nearest is None else db(nearest[0]),
        "gain_w_radps": None if nearest is None else float(nearest[1]),
        "gain_upper_db": None if upper is None else db(upper[0]),
        "gain_upper_w_radps": None if upper is None else float(upper[1]),
        "gain_lower_db": None if lower is None else db(lower[0]),
        "gain_lower_w_radps": None if lower is None else float(lower[1]),
        "phase_deg": None if not np.isfinite(pm) else float(pm),
        "phase_w_radps": None if not np.isfinite(pm) else float(wgc),
        "delay_s": None if delay is None else float(delay[0]),
        "delay_w_radps": None if delay is None else float(delay[1]),
        "disk_alpha_grid": float(dm),
        "disk_gain_db_grid": float(dgm),
        "disk_phase_deg_grid": float(dpm),
        "disk_alpha_refined": float(refined),
        "disk_w_radps_refined": float(w_ref),
    }


def main():
    kv = lqr_gain(VERT_A, VERT_B, VERT_MAX)
    kh = lqr_gain(HOR_A, HOR_B, HOR_MAX)
    cases = [
        case("table1-vertical-lqr-T0.1", VERT_A, VERT_B, kv, 0.1),
        case("table1-horizontal-lqr-T0.1", HOR_A, HOR_B, kh, 0.1),
        case("table1-vertical-lqr-T0.5", VERT_A, VERT_B, kv, 0.5),
        case("table1-horizontal-lqr-T0.15", HOR_A, HOR_B, kh, 0.15),
        # Three first-order lags in series, output fed back: an interior phase crossover
        # (continuous: 1/(s+1)^3 with gain 3 crosses -180 deg at sqrt(3) rad/s, GM = 8/3).
        case("three-lags-T0.1", [[-1.0, 0.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, -1.0]],
             [[1.0], [0.0], [0.0]], [[0.0, 0.0, 3.0]], 0.1),
        # An unstable second-order plant held by a PD-like state feedback: a downward gain
        # margin (at DC) as well as an upward one.
        case("unstable-pd-T0.05", [[0.0, 1.0], [4.0, -0.5]], [[0.0], [2.0]], [[6.0, 1.5]], 0.05),
    ]
    doc = {
        "generated_by": (f"scripts/reference/margins.py with Python {sys.version.split()[0]}, "
                         f"numpy {np.__version__}, scipy {scipy.__version__}, control {control.__version__}"),
        "cases": cases,
    }
    with open(OUT, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
