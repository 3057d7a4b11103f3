"""Test (b): a pymavlink script integrating a simple plant drives `xrudder autopilot`; its
commands must equal, bit for bit, the Rust autopilot's fed the same float32-rounded
measurements (`xrudder autopilot --replay`); a non-finite and an implausible state are
rejected (the last command held); then the link is cut and the last safe command must be
held, with the heartbeat CRITICAL. Loopback only; every wait is bounded."""

import math
import os
import random
import sys
import tempfile
import time

from peer_common import (Check, ROOT, connect, counts, f32, f32_bits, finish, free_port,
                         start, virtual_of, xrudder)

FIN_LIMIT = math.radians(25.0)
DT = 0.1  # the LQR's call period for paper-heading's gains (control_dt_s)
STEPS = 300


class Plant:
    """A simple plant: constant surge, first-order yaw rate and a damped pitch with
    restoring, from the virtual rudder and stern planes of the fins; Euler at DT."""

    def __init__(self):
        self.u = 1.543
        self.x = self.y = 0.0
        self.z = 5.0
        self.psi = self.r = 0.0
        self.theta = self.q = 0.0
        self.phi = self.p = 0.0

    def step(self, fins_rad):
        dr, ds = virtual_of(fins_rad)
        self.r += DT * (-self.r / 2.0 - 0.15 * dr)
        self.q += DT * (-self.q / 1.0 - 0.6 * self.theta - 0.3 * ds)
        self.p += DT * (-self.p / 0.5 - 0.5 * self.phi)
        self.psi += DT * self.r
        self.theta += DT * self.q
        self.phi += DT * self.p
        self.x += DT * self.u * math.cos(self.psi)
        self.y += DT * self.u * math.sin(self.psi)
        self.z += DT * (-self.u * math.sin(self.theta))

    def fields(self, setpoint):
        """The sent fields, float32: attitude, position, NED velocity, setpoint."""
        vn = self.u * math.cos(self.theta) * math.cos(self.psi)
        ve = self.u * math.cos(self.theta) * math.sin(self.psi)
        vd = -self.u * math.sin(self.theta)
        yaw = (self.psi + math.pi) % (2 * math.pi) - math.pi
        v = [self.phi, self.theta, yaw, self.p, self.q, self.r, self.x, self.y, self.z,
             vn, ve, vd, setpoint[0], setpoint[1]]
        return [f32(a) for a in v]


def send_state(conn, t_ms, f):
    conn.mav.set_position_target_local_ned_send(t_ms, 0, 0, 1, 0b100111111011, 0, 0, f[12],
                                                0, 0, 0, 0, 0, 0, f[13], 0)
    conn.mav.attitude_send(t_ms, f[0], f[1], f[2], f[3], f[4], f[5])
    conn.mav.local_position_ned_send(t_ms, f[6], f[7], f[8], f[9], f[10], f[11])


def wait_command(conn, t_ms, timeout=2.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = conn.recv_match(type="HIL_ACTUATOR_CONTROLS", blocking=True, timeout=0.2)
        if m is not None and m.time_usec == t_ms * 1000:
            return list(m.controls[:4])
    return None


def main(fuzz=None):
    c = Check("autopilot_plant" if fuzz is None else "autopilot_fuzz")
    tmp = tempfile.mkdtemp()
    gains = os.path.join(tmp, "paper.gains")
    rc, so, se = finish(start([xrudder(), "design", "--scenario",
                               os.path.join(ROOT, "scenarios", "paper-heading.toml"), "--export", gains]), 120)
    if rc != 0:
        sys.exit(f"FAIL: gains export: {se}")
    port = free_port()
    conn = connect(f"udpin:127.0.0.1:{port}", system=1)
    duration = 12.0
    proc = start([xrudder(), "autopilot", gains, "--controller", "lqr", "--mavlink",
                  f"udpout:127.0.0.1:{port}", "--link-timeout-s", "0.5", "--duration-s", str(duration)])
    t_start = time.monotonic()
    hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5.0)
    c.ok(hb is not None and hb.type == 12, "the autopilot's heartbeat arrives (MAV_TYPE_SUBMARINE)")
    plant = Plant()
    rows, got = [], []
    for k in range(STEPS):
        t_ms = 100 * (k + 1)
        sp = (5.0, math.radians(60.0)) if k >= 20 else (5.0, 0.0)
        f = plant.fields(sp)
        if k == 150:
            f[1] = float("nan")  # a non-finite pitch: the core must reject it and hold
        if k == 151:
            f[8] = f32(1e6)  # an implausible depth
        if fuzz:
            fuzz(conn, k)
        send_state(conn, t_ms, f)
        cmd = wait_command(conn, t_ms)
        if cmd is None:
            c.ok(False, f"a command for t = {t_ms} ms")
            break
        rows.append([t_ms] + f)
        got.append(cmd)
        plant.step([a * FIN_LIMIT for a in cmd])
    c.ok(len(got) == STEPS, f"{STEPS} commands, one per state (got {len(got)})")
    c.ok(got[150] == got[149] and got[151] == got[149], "a NaN and an implausible state hold the last command")
    c.ok(got[152] != got[149] or got[153] != got[149], "commands resume after them")
    # The Rust autopilot fed the same float32 rows.
    replay = os.path.join(tmp, "rows.txt")
    with open(replay, "w") as fh:
        for r in rows:
            fh.write(" ".join(repr(v) for v in r) + "\n")
    rc, so, se = finish(start([xrudder(), "autopilot", gains, "--controller", "lqr", "--replay", replay]), 60)
    c.ok(rc == 0, f"replay ran (rc {rc}) {se.strip()}")
    expect = [list(map(int, l.split())) for l in so.strip().split("\n")]
    mism = [i for i, (e, g) in enumerate(zip(expect, got))
            if e[0] != rows[i][0] or e[1:] != [f32_bits(v) for v in g]]
    c.ok(len(expect) == len(got) and not mism,
         f"every command equals the Rust autopilot's bit for bit ({len(expect)} rows, mismatches {mism[:5]})")
    moved = max(abs(g[0]) for g in got)
    c.ok(moved > 0.05, f"the fins moved (largest |control| {moved:.3f})")
    heading = math.degrees(plant.psi)
    print(f"  simple plant: heading {heading:.2f} deg, depth {plant.z:.3f} m after {STEPS * DT:.0f} s")
    # Cut the link: the last safe command is held, sent every call period, with the
    # heartbeat CRITICAL.
    last = got[-1]
    t_last = rows[-1][0]
    held, hbs = [], []
    end = time.monotonic() + 2.0
    while time.monotonic() < end:
        m = conn.recv_match(type=["HIL_ACTUATOR_CONTROLS", "HEARTBEAT"], blocking=True, timeout=0.2)
        if m is None:
            continue
        if m.get_type() == "HEARTBEAT":
            hbs.append(m.system_status)
        else:
            held.append((m.time_usec, list(m.controls[:4])))
    c.ok(len(held) >= 10, f"held commands keep coming after the cut ({len(held)} in 2 s, link time-out 0.5 s)")
    c.ok(all(h[1] == last and h[0] == t_last * 1000 for h in held), "every held command is the last safe one")
    c.ok(5 in hbs, f"the heartbeat says CRITICAL during the loss (states {hbs})")
    # The link comes back: fresh commands again.
    f = plant.fields((5.0, math.radians(60.0)))
    send_state(conn, t_last + 100, f)
    back = wait_command(conn, t_last + 100)
    c.ok(back is not None, "commands resume when the states come back")
    rc, so, se = finish(proc, duration + 20.0 - (time.monotonic() - t_start))
    print(so, end="")
    c.ok(rc == 0, f"the autopilot ran its --duration-s and exited 0 (rc {rc}) {se.strip()}")
    n = counts(so)
    # The cut, and the end of the script before --duration-s runs out.
    c.ok(" 2 link losses" in so, "two link losses reported (the cut, and the quiet end)")
    c.ok("2 measurements rejected" in so, "two measurements rejected reported")
    if fuzz:
        return c, n, so
    c.done()


if __name__ == "__main__":
    main()
