"""Notebook-style walk through xrudder from Python (each `# %%` is a Jupyter cell).

Designs the paper's X-rudder vehicle, checks its LQR against python-control when that is
installed, flies LQR and L1AC through the lake scenario (waves, current, sensor noise) and
plots heading, depth and fins with matplotlib.

    python examples/python/lqr_vs_l1ac_lake.py [--out DIR]    # from the repository root
"""

# %% Imports and paths
import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")  # files, no window (drop this line in a notebook)
import matplotlib.pyplot as plt
import numpy as np

import xrudder

ROOT = pathlib.Path(__file__).resolve().parents[2]
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", default=str(ROOT / "out" / "python"), help="figure directory")
args = parser.parse_args()
out = pathlib.Path(args.out)
out.mkdir(parents=True, exist_ok=True)

# %% The vehicle, its trim and plane models
vehicle = xrudder.Vehicle.from_file(ROOT / "vehicles/paper-xrudder.toml", preset="paper-corrected")
trim = vehicle.trim()
print(f"{vehicle.name}: trim speed {trim['nu'][0]:.3f} m/s, pitch {np.degrees(trim['eta'][4]):.3f} deg")
planes = vehicle.linearise()
for name, p in planes.items():
    print(f"  {name:10s} states {p.states}, open-loop poles {np.round(np.linalg.eigvals(p.A), 4)}")

# %% The paper's continuous LQR, and python-control on the same model
d = xrudder.design(vehicle, control_dt=0.1, lqr_design="continuous")
hv = d.lqr["horizontal"]
print("heading LQR K =", hv["K"].ravel(), " E =", np.round(hv["closed_loop_eigenvalues"], 4))
try:
    import control

    k, _, _ = control.lqr(hv["A"], hv["B"], hv["Q"], np.array([[hv["R"]]]))
    print(f"  python-control's K differs by {np.max(np.abs(k - hv['K'])):.1e}")
except ImportError:
    print("  (python-control not installed: no cross-check)")
m = d.margins["lqr"]["horizontal"]
print(f"  heading loop margins: gain {m['gain_db']:.1f} dB, phase {m['phase_deg']:.1f} deg")

# %% LQR vs L1AC in the lake (one scenario, one seed, the same waves for both)
lake = xrudder.Scenario.from_file(ROOT / "scenarios/lake-heading.toml")
cmp = xrudder.compare(lake, ["lqr", "l1ac"])
cols = ["heading_overshoot_deg", "heading_steady_error_deg", "depth_max_deviation_m", "rudder_rms_deg"]
print(cmp.metrics[cols].to_string() if hasattr(cmp.metrics, "to_string") else cmp.metrics)

# %% Figures
fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
for name, run in cmp.runs.items():
    df = run.data
    ax[0].plot(df["time_s"], df["heading_deg"], label=name)
    ax[1].plot(df["time_s"], df["depth_m"], label=name)
    ax[2].plot(df["time_s"], df["delta_r_deg"], label=name)
first = next(iter(cmp.runs.values())).data
ax[0].plot(first["time_s"], first["heading_ref_deg"], "k--", lw=0.8, label="reference")
ax[0].set_ylabel("heading, deg")
ax[1].set_ylabel("depth, m")
ax[1].invert_yaxis()
ax[2].set_ylabel("rudder δr, deg")
ax[2].set_xlabel("time, s")
ax[0].legend()
fig.suptitle(f"{lake.name}: LQR vs L1AC")
fig.tight_layout()
png = out / "lake-lqr-vs-l1ac.png"
fig.savefig(png, dpi=110)
print(f"wrote {png}")
