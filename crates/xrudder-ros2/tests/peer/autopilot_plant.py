"""Test (b): a Cyclone DDS script integrating a simple plant drives `xrudder-ros2 autopilot`;
its fin commands must equal, bit for bit, the Rust autopilot's fed the same f64 samples
(`xrudder-ros2 autopilot --replay`). A non-finite and an implausible state are rejected by
the core (the last command held), a state with a non-unit quaternion is dropped and
counted. Loopback only; every wait is bounded."""

import math
import os
import struct
import sys
import tempfile
import time

from peer_common import (ROOT, Check, Header, JointState, Odometry, Peer, Point, Pose, PoseStamped,
                         Quaternion, Time, counts, finish, odometry_of_ned, start, valid,
                         virtual_of, xrudder_ros2)

DT = 0.1  # the LQR's call period for paper-heading's gains (control_dt_s)
STEPS = 300
DOMAIN = 42
BAD_QUATERNION = 152


def xrudder():
    exe = os.environ.get("XRUDDER", os.path.join(ROOT, "target", "release", "xrudder"))
    if not os.path.exists(exe):
        sys.exit(f"FAIL: {exe} not found (cargo build --release -p xrudder-cli)")
    return exe


def bits(v):
    return struct.unpack("<Q", struct.pack("<d", v))[0]


class Plant:
    """A simple plant (the MAVLink tests' one): constant surge, first-order yaw rate and a
    damped pitch with restoring, from the virtual rudder and stern planes; Euler at DT."""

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


def setpoint_pose(stamp, depth, heading):
    """Depth and heading as a pose in odom: z = -depth, ENU yaw = 90 deg - heading."""
    yaw = math.pi / 2 - heading
    return PoseStamped(header=Header(stamp=stamp, frame_id="odom"),
                       pose=Pose(position=Point(x=0.0, y=0.0, z=-depth),
                                 orientation=Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2),
                                                        w=math.cos(yaw / 2))))


def wait_fins(reader, stamp, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for s in valid(reader.take(16)):
            if (s.header.stamp.sec, s.header.stamp.nanosec) == (stamp.sec, stamp.nanosec):
                return list(s.position), list(s.name)
        time.sleep(0.0002)
    return None, None


def main(fuzz=None, domain=DOMAIN):
    c = Check("ros2 autopilot_plant" if fuzz is None else "ros2 autopilot_fuzz")
    tmp = tempfile.mkdtemp()
    gains = os.path.join(tmp, "paper.gains")
    rc, so, se = finish(start([xrudder(), "design", "--scenario",
                               os.path.join(ROOT, "scenarios", "paper-heading.toml"),
                               "--export", gains]), 120)
    if rc != 0:
        sys.exit(f"FAIL: gains export: {se}")
    peer = Peer(domain, "/auv1")
    odom_w = peer.writer("odom", Odometry)
    sp_w = peer.writer("setpoint", PoseStamped)
    fins_r = peer.reader("fins", JointState)
    proc = start([xrudder_ros2(), "autopilot", gains, "--controller", "lqr", "--namespace",
                  "/auv1", "--domain", str(domain), "--only-network", "127.0.0.1",
                  "--max-calls", str(STEPS - 1), "--duration-s", "120"])
    plant = Plant()
    rows, got = [], []
    names = None
    for k in range(STEPS):
        stamp = Time(sec=(k + 1) // 10, nanosec=((k + 1) % 10) * 100_000_000)
        heading_sp = math.radians(60.0) if k >= 20 else 0.0
        o = odometry_of_ned(stamp, plant.x, plant.y, plant.z, plant.phi, plant.theta, plant.psi,
                            plant.u, 0.0, 0.0, plant.p, plant.q, plant.r)
        if k == 150:
            o.twist.twist.linear.z = float("nan")  # a non-finite heave: the core holds
        if k == 151:
            o.pose.pose.position.z = -1e6  # an implausible depth: the core holds
        if k == BAD_QUATERNION:
            o.pose.pose.orientation.w = 0.5  # not a unit quaternion: dropped, no answer
        sp = setpoint_pose(stamp, 5.0, heading_sp)
        if fuzz:
            fuzz(peer, k)
        # The first state may go out before discovery: repeat until answered.
        cmd = None
        for _ in range(20 if k == 0 else 1):
            sp_w.write(sp)
            odom_w.write(o)
            cmd, names = wait_fins(fins_r, stamp, 0.5 if k == 0 else
                                   (0.3 if k == BAD_QUATERNION else 2.0))
            if cmd is not None:
                break
        if k == BAD_QUATERNION:
            c.ok(cmd is None, "a non-unit quaternion gets no command")
            continue
        if cmd is None:
            c.ok(False, f"a command for step {k}")
            break
        p, q = o.pose.pose, sp.pose
        tw = o.twist.twist
        rows.append([stamp.sec, stamp.nanosec, p.position.x, p.position.y, p.position.z,
                     p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w,
                     tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y,
                     tw.angular.z, q.position.z, q.orientation.x, q.orientation.y,
                     q.orientation.z, q.orientation.w])
        got.append(cmd)
        plant.step(cmd)
    c.ok(len(got) == STEPS - 1, f"{STEPS - 1} commands, one per valid state (got {len(got)})")
    c.ok(names == ["fin1", "fin2", "fin3", "fin4"], f"the fins are named ({names})")
    if len(got) == STEPS - 1:
        c.ok(got[150] == got[149] and got[151] == got[149],
             "a NaN and an implausible state hold the last command")
        c.ok(got[152] != got[149] or got[153] != got[149], "commands resume after them")
    replay = os.path.join(tmp, "rows.txt")
    with open(replay, "w") as fh:
        for r in rows:
            fh.write(" ".join(repr(v) for v in r) + "\n")
    rc2, so2, se2 = finish(start([xrudder_ros2(), "autopilot", gains, "--controller", "lqr",
                                  "--replay", replay]), 60)
    c.ok(rc2 == 0, f"replay ran (rc {rc2}) {se2.strip()}")
    expect = [list(map(int, line.split())) for line in so2.strip().split("\n") if line]
    mism = [i for i, (e, g) in enumerate(zip(expect, got))
            if e[:2] != rows[i][:2] or e[2:] != [bits(v) for v in g]]
    c.ok(len(expect) == len(got) and not mism,
         f"every command equals the Rust autopilot's bit for bit ({len(expect)} rows, "
         f"mismatches {mism[:5]})")
    moved = max(abs(g[0]) for g in got) if got else 0.0
    c.ok(moved > 0.01, f"the fins moved (largest |fin1| {moved:.4f} rad)")
    print(f"  simple plant: heading {math.degrees(plant.psi):.2f} deg, depth {plant.z:.3f} m "
          f"after {STEPS * DT:.0f} s")
    rc, so, se = finish(proc, 30.0)
    print(so, se, sep="", end="")
    c.ok(rc == 0, f"the autopilot stopped at --max-calls and exited 0 (rc {rc})")
    n = counts(so)
    c.ok("2 measurements rejected" in so, "two measurements rejected reported")
    c.ok(n.get("rejected", 0) >= 1, f"the non-unit quaternion counted as rejected ({n})")
    if fuzz:
        return c, n, so
    c.done()


if __name__ == "__main__":
    main()
