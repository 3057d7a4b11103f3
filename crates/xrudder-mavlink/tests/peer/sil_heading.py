"""Test (a): a pymavlink autopilot of its own flies `xrudder sil` through the paper's heading
step (scenarios/paper-heading.toml: 60 deg at 5 m); two lockstep runs give identical CSV
bytes; with no peer, `sil` exits non-zero after its time-out. Also the peer loop used by
fuzz.py. Loopback only; every wait is bounded."""

import math
import os
import sys
import tempfile
import time

from peer_common import Check, connect, finish, fins_of, free_port, start, wrap, xrudder, ROOT

SCENARIO = os.path.join(ROOT, "scenarios", "paper-heading.toml")
FIN_LIMIT = math.radians(25.0)  # vehicles/paper-xrudder.toml [fins] max_deg


class Pilot:
    """A simple heading and depth autopilot: PD on heading to the rudder, depth to a pitch
    command (with an integral) and PD on pitch to the stern planes. Its state advances once
    per new time stamp, so a repeated datagram gets the same answer."""

    def __init__(self):
        self.last_t = None
        self.last_cmd = [0.0] * 4
        self.z_int = 0.0

    def command(self, t_us, att, pos, sp):
        if t_us == self.last_t:
            return self.last_cmd
        dt = 0.1 if self.last_t is None else (t_us - self.last_t) * 1e-6
        self.last_t = t_us
        e_psi = wrap(sp.yaw - att.yaw)
        # Positive rudder turns to port (yaw moment N < 0): rudder = -k e + k_r r.
        dr = -0.8 * e_psi + 1.5 * att.yawspeed
        e_z = sp.z - pos.z
        self.z_int = max(-2.0, min(2.0, self.z_int + e_z * dt))
        theta_ref = max(-0.3, min(0.3, -(0.25 * e_z + 0.02 * self.z_int)))
        # Positive stern planes pitch the nose down: stern = -k (theta_ref - theta) + k_q q.
        ds = -1.5 * (theta_ref - att.pitch) + 1.0 * att.pitchspeed
        fins = fins_of(dr, ds, -0.5 * att.roll)
        self.last_cmd = [max(-1.0, min(1.0, f / FIN_LIMIT)) for f in fins]
        return self.last_cmd


def fly(conn, deadline, inject=None, proc=None):
    """Answer the simulator until it stops sending; `inject(conn, k)` may send extra
    datagrams before each answer. Returns the number of answers."""
    pilot = Pilot()
    msgs = {}
    answers = 0
    quiet_since = time.monotonic()
    while time.monotonic() < deadline:
        m = conn.recv_match(blocking=True, timeout=0.2)
        if m is None:
            if proc is not None and proc.poll() is not None:
                break
            if answers and time.monotonic() - quiet_since > 3.0:
                break
            conn.mav.heartbeat_send(6, 8, 0, 0, 4)  # a GCS-style peer: say hello
            continue
        quiet_since = time.monotonic()
        kind = m.get_type()
        if kind in ("HIL_SENSOR", "ATTITUDE", "LOCAL_POSITION_NED", "SET_POSITION_TARGET_LOCAL_NED"):
            msgs[kind] = m
        if len(msgs) == 4:
            t_us = msgs["HIL_SENSOR"].time_usec
            sp = msgs["SET_POSITION_TARGET_LOCAL_NED"]
            if not (msgs["ATTITUDE"].time_boot_ms == msgs["LOCAL_POSITION_NED"].time_boot_ms
                    == sp.time_boot_ms == t_us // 1000):
                continue
            c = pilot.command(t_us, msgs["ATTITUDE"], msgs["LOCAL_POSITION_NED"], sp)
            if inject:
                inject(conn, answers, t_us)
            conn.mav.hil_actuator_controls_send(t_us, c + [0.0] * 12, 32, 1)
            answers += 1
            msgs = {}
    return answers


def run_sil(out, inject=None, timeout_s=10.0):
    port = free_port()
    t0 = time.monotonic()
    proc = start([xrudder(), "sil", SCENARIO, "--mavlink", f"udpin:127.0.0.1:{port}",
                  "--out", out, "--timeout-s", str(timeout_s)])
    time.sleep(0.3)
    conn = connect(f"udpout:127.0.0.1:{port}")
    conn.mav.heartbeat_send(6, 8, 0, 0, 4)
    answers = fly(conn, time.monotonic() + 120.0, inject, proc)
    rc, so, se = finish(proc, 30.0)
    conn.close()
    return rc, so, se, answers, time.monotonic() - t0


def last_row(csv):
    with open(csv) as f:
        header = f.readline().strip().split(",")
        rows = f.read().strip().split("\n")
    last = dict(zip(header, map(float, rows[-1].split(","))))
    return last, len(rows)


def main():
    c = Check("sil_heading")
    with tempfile.TemporaryDirectory() as tmp:
        outs = []
        for run in range(2):
            out = os.path.join(tmp, f"run{run}")
            rc, so, se, answers, wall = run_sil(out)
            print(so, se, sep="")
            print(f"  run {run}: {answers} answers, wall {wall:.2f} s (sil's own line above)")
            c.ok(rc == 0, f"run {run}: sil exited 0 (got {rc})")
            c.ok(answers == 601, f"run {run}: 601 lockstep answers (got {answers})")
            outs.append(out)
        last, n = last_row(os.path.join(outs[0], "sil.csv"))
        c.ok(n == 601, f"601 rows (got {n})")
        c.ok(abs(last["time_s"] - 60.0) < 1e-9, f"ends at 60 s (got {last['time_s']})")
        c.ok(abs(last["heading_deg"] - 60.0) <= 2.0, f"heading 60 +- 2 deg at the end (got {last['heading_deg']:.3f})")
        c.ok(abs(last["depth_m"] - 5.0) <= 0.1, f"depth 5 +- 0.1 m at the end (got {last['depth_m']:.4f})")
        a = open(os.path.join(outs[0], "sil.csv"), "rb").read()
        b = open(os.path.join(outs[1], "sil.csv"), "rb").read()
        c.ok(a == b, f"two lockstep runs give identical CSV bytes ({len(a)} bytes)")
        c.ok(os.path.exists(os.path.join(outs[0], "sil-metrics.json")), "sil-metrics.json written")
        # No peer: a clear error after the time-out, not a hang.
        port = free_port()
        t0 = time.monotonic()
        proc = start([xrudder(), "sil", SCENARIO, "--mavlink", f"udpin:127.0.0.1:{port}",
                      "--out", os.path.join(tmp, "nopeer"), "--timeout-s", "1.5"])
        rc, so, se = finish(proc, 20.0)
        dt = time.monotonic() - t0
        print(se, end="")
        c.ok(rc is not None and rc != 0, f"no peer: non-zero exit (got {rc})")
        c.ok(1.5 <= dt < 10.0, f"no peer: ends after its 1.5 s time-out (took {dt:.2f} s)")
        c.ok("no MAVLink peer" in se, "no peer: the error says so")
        c.ok(not os.path.exists(os.path.join(tmp, "nopeer", "sil.csv")), "no peer: no CSV left behind")
    c.done()


if __name__ == "__main__":
    main()
