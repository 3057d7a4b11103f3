"""Fly xrudder's autopilot in a simulator written in Python.

The plant here is a small PythonVehicleSimulator-style model integrated in numpy: the
vehicle's own linear plane models about trim (``Vehicle.linearise``), driven by the four
fin angles through the effectiveness matrix, with a first-order fin actuator. Any other
simulator (PythonVehicleSimulator, HoloOcean, your own) plugs in the same way: call
``Autopilot.update(measurement, reference)`` every ``call_period_s`` and apply the fins.

    python examples/python/fly_own_simulator.py        # from the repository root
"""

import pathlib

import numpy as np

import xrudder

ROOT = pathlib.Path(__file__).resolve().parents[2]

# The gains the vehicle would fly: exported from a design (or read from
# `xrudder design ... --export FILE`).
vehicle = xrudder.Vehicle.from_file(ROOT / "vehicles/paper-xrudder.toml", preset="paper-corrected")
gains = xrudder.design(vehicle, control_dt=0.1).export()
autopilot = xrudder.Autopilot(gains, controller="lqr")
T = autopilot.call_period_s

# The plant: three plane models about trim, states in deviation from it.
planes = vehicle.linearise()
trim = vehicle.trim()
A = [planes[p].A for p in ("vertical", "horizontal", "roll")]
B = [planes[p].B[:, 0] for p in ("vertical", "horizontal", "roll")]
E = vehicle.effectiveness_matrix  # virtual [δr, δs, δp] = E @ fins
fins_trim = np.array(trim["fins"])
x_trim = [np.array([trim["nu"][2], trim["nu"][4], trim["eta"][4], 0.0]), np.zeros(3), np.zeros(2)]
depth0 = 5.0
x = [np.zeros(4), np.zeros(3), np.zeros(2)]
fins = fins_trim.copy()
fin_tau = 0.1  # s, the actuator's time constant


def deriv(x, fins):
    v = E @ (fins - fins_trim)  # δr, δs, δp about trim
    u = (v[1], v[0], v[2])  # vertical plane takes δs, horizontal δr, roll δp
    return [A[i] @ x[i] + B[i] * u[i] for i in range(3)]


dt = 0.01
steps = int(round(T / dt))
reference = {"depth_m": depth0, "heading_rad": np.radians(30.0)}
for k in range(int(60.0 / T)):
    vert = x_trim[0] + x[0]
    measurement = {
        "w_mps": vert[0], "q_radps": vert[1], "theta_rad": vert[2], "depth_m": depth0 + x[0][3],
        "v_mps": x[1][0], "r_radps": x[1][1], "psi_rad": x[1][2],
        "p_radps": x[2][0], "phi_rad": x[2][1],
    }
    command, status = autopilot.update(measurement, reference)
    for _ in range(steps):  # RK4 of the plant and the actuator over one period
        def f(xs, fs):
            return deriv(xs, fs), (command - fs) / fin_tau
        k1 = f(x, fins)
        k2 = f([a + dt / 2 * b for a, b in zip(x, k1[0])], fins + dt / 2 * k1[1])
        k3 = f([a + dt / 2 * b for a, b in zip(x, k2[0])], fins + dt / 2 * k2[1])
        k4 = f([a + dt * b for a, b in zip(x, k3[0])], fins + dt * k3[1])
        x = [a + dt / 6 * (p + 2 * q + 2 * r + s) for a, p, q, r, s in zip(x, k1[0], k2[0], k3[0], k4[0])]
        fins = fins + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    if k % 100 == 0:
        print(f"t = {k * T:5.1f} s  heading {np.degrees(x[1][2]):7.3f} deg  depth {depth0 + x[0][3]:.4f} m"
              f"  fins {np.round(np.degrees(command), 2)} deg  saturated {status['allocation_saturated']}")

heading_err = np.degrees(x[1][2]) - 30.0
depth_err = x[0][3]
print(f"after 60 s: heading error {heading_err:+.4f} deg, depth error {depth_err:+.5f} m")
assert abs(heading_err) < 1.0 and abs(depth_err) < 0.1, "the autopilot did not hold its command"
