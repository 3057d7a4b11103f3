"""Test (d): link loss. A Cyclone DDS peer flies `xrudder-ros2 autopilot --link-timeout-s 0.5`
in lockstep for 30 states, then stops sending states for 2 s: the autopilot must keep
publishing the last command (bit for bit, stamped with the last state's stamp) about once a
call period after the time-out, then answer fresh states again when they resume, and report
one link loss and the held commands it sent. Loopback only; every wait is bounded."""

import math
import re
import os
import tempfile
import time

from autopilot_plant import Plant, setpoint_pose, wait_fins, xrudder
from peer_common import (ROOT, Check, JointState, Odometry, Peer, PoseStamped, Time, finish,
                         odometry_of_ned, start, valid, xrudder_ros2)

DOMAIN = 44
TIMEOUT_S = 0.5
SILENCE_S = 2.0
PERIOD_S = 0.1  # the LQR's call period for paper-heading's gains


def stamp_of(k):
    return Time(sec=(k + 1) // 10, nanosec=((k + 1) % 10) * 100_000_000)


def main():
    c = Check("ros2 link_loss")
    tmp = tempfile.mkdtemp()
    gains = os.path.join(tmp, "paper.gains")
    rc, so, se = finish(start([xrudder(), "design", "--scenario",
                               os.path.join(ROOT, "scenarios", "paper-heading.toml"),
                               "--export", gains]), 120)
    if rc != 0:
        c.ok(False, f"gains export: {se}")
        c.done()
    peer = Peer(DOMAIN, "/auv1")
    odom_w = peer.writer("odom", Odometry)
    sp_w = peer.writer("setpoint", PoseStamped)
    fins_r = peer.reader("fins", JointState)
    proc = start([xrudder_ros2(), "autopilot", gains, "--controller", "lqr", "--namespace",
                  "/auv1", "--domain", str(DOMAIN), "--only-network", "127.0.0.1",
                  "--link-timeout-s", str(TIMEOUT_S), "--max-calls", "40", "--duration-s", "60"])
    plant = Plant()

    def fly(k, first=False):
        stamp = stamp_of(k)
        o = odometry_of_ned(stamp, plant.x, plant.y, plant.z, plant.phi, plant.theta, plant.psi,
                            plant.u, 0.0, 0.0, plant.p, plant.q, plant.r)
        sp = setpoint_pose(stamp, 5.0, math.radians(60.0) if k >= 5 else 0.0)
        for _ in range(20 if first else 1):
            sp_w.write(sp)
            odom_w.write(o)
            cmd, _ = wait_fins(fins_r, stamp, 0.5 if first else 2.0)
            if cmd is not None:
                plant.step(cmd)
                return cmd
        return None

    last = None
    for k in range(30):
        last = fly(k, first=(k == 0))
        if last is None:
            c.ok(False, f"a command for state {k}")
            break
    held = []
    if last is not None:
        t0 = time.monotonic()
        while time.monotonic() - t0 < SILENCE_S:
            for s in valid(fins_r.take(16)):
                held.append((time.monotonic() - t0, (s.header.stamp.sec, s.header.stamp.nanosec),
                             list(s.position)))
            time.sleep(0.0005)
        want = stamp_of(29)
        c.ok(all(st == (want.sec, want.nanosec) for _, st, _ in held),
             "every held command has the last state's stamp")
        c.ok(all(p == last for _, _, p in held), "every held command is the last one, bit for bit")
        first = held[0][0] if held else float("nan")
        c.ok(TIMEOUT_S - 0.05 <= first < TIMEOUT_S + 0.3,
             f"the hold starts after the time-out (first at {first:.3f} s)")
        # (SILENCE_S - TIMEOUT_S) / PERIOD_S = 15 expected; the first goes at the time-out.
        c.ok(12 <= len(held) <= 18, f"about one held command per period ({len(held)} in "
                                    f"{SILENCE_S - TIMEOUT_S:.1f} s)")
        resumed = [fly(k) for k in range(30, 40)]
        c.ok(all(r is not None for r in resumed), "fresh states are answered again")
    rc, so, se = finish(proc, 30.0)
    print(so, se, sep="", end="")
    c.ok(rc == 0, f"the autopilot stopped at --max-calls and exited 0 (rc {rc})")
    m = re.search(r"(\d+) link losses, (\d+) held commands sent", so)
    c.ok(m is not None and int(m.group(1)) == 1, "one link loss reported")
    # The summary counts every held command published; the peer may miss none of the
    # reliable ones, and the autopilot may send one more as the states resume.
    c.ok(m is not None and len(held) <= int(m.group(2)) <= len(held) + 2,
         f"the held commands reported ({m.group(2) if m else '?'}) are those received "
         f"({len(held)})")
    c.done()


if __name__ == "__main__":
    main()
