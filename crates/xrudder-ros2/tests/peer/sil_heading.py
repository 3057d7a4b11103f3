"""Test (a): a Cyclone DDS controller of its own flies `xrudder-ros2 sil` through the paper's
heading step (scenarios/paper-heading.toml: 60 deg at 5 m); two lockstep runs give identical
CSV bytes; with `--log-format mcap` two runs give the same bytes and (XRUDDER_MCAP_PY set) the
MCAP decodes to the CSV's values. Test (d): with no peer, `sil` exits non-zero after its
time-out. Loopback only; every wait is bounded."""

import math
import os
import tempfile
import time

from peer_common import (ROOT, Check, JointState, Header, Odometry, PoseStamped, Peer, counts,
                         finish, fins_of, ned_of_odometry, start, valid, wrap, xrudder_ros2)

SCENARIO = os.path.join(ROOT, "scenarios", "paper-heading.toml")
FIN_LIMIT = math.radians(25.0)  # vehicles/paper-xrudder.toml [fins] max_deg
DOMAIN = 41
NS = "/auv1"


class Pilot:
    """A simple heading and depth autopilot (the MAVLink tests' one): PD on heading to the
    rudder, depth to a pitch command (with an integral) and PD on pitch to the stern planes,
    all in NED/FRD after this file's own conversion of the ENU/FLU odometry. Its state
    advances once per new stamp, so a repeated state gets the same answer."""

    def __init__(self):
        self.last_t = None
        self.last_cmd = [0.0] * 4
        self.z_int = 0.0

    def command(self, t, odom, sp_depth, sp_heading):
        if t == self.last_t:
            return self.last_cmd
        dt = 0.1 if self.last_t is None else t - self.last_t
        self.last_t = t
        _, _, z, roll, pitch, yaw, _, _, _, _, q, r = ned_of_odometry(odom)
        e_psi = wrap(sp_heading - yaw)
        dr = -0.8 * e_psi + 1.5 * r
        e_z = sp_depth - z
        self.z_int = max(-2.0, min(2.0, self.z_int + e_z * dt))
        theta_ref = max(-0.3, min(0.3, -(0.25 * e_z + 0.02 * self.z_int)))
        ds = -1.5 * (theta_ref - pitch) + 1.0 * q
        fins = fins_of(dr, ds, -0.5 * roll)
        self.last_cmd = [max(-FIN_LIMIT, min(FIN_LIMIT, f)) for f in fins]
        return self.last_cmd


def setpoint_of(p):
    """Depth (m) and heading (rad, NED) of a setpoint pose: z = -depth, ENU yaw = 90 - heading."""
    q = p.pose.orientation
    yaw_enu = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
    return -p.pose.position.z, wrap(math.pi / 2 - yaw_enu)


def stamp_key(h):
    return (h.stamp.sec, h.stamp.nanosec)


def fly(peer, deadline, proc, inject=None):
    """Answer the simulator until it exits; `inject(k, stamp)` may publish extra samples
    before each answer. Returns the number of answers."""
    odom_r = peer.reader("odom", Odometry)
    sp_r = peer.reader("setpoint", PoseStamped)
    fins_w = peer.writer("fins", JointState)
    pilot = Pilot()
    odoms, sps = {}, {}
    answered = set()
    answers = 0
    while time.monotonic() < deadline:
        got = False
        for s in valid(sp_r.take(64)):
            sps[stamp_key(s.header)] = s
            got = True
        for s in valid(odom_r.take(64)):
            odoms[stamp_key(s.header)] = s
            got = True
        for k in sorted(set(odoms) & set(sps)):
            o, sp = odoms.pop(k), sps.pop(k)
            t = k[0] + k[1] * 1e-9
            depth, heading = setpoint_of(sp)
            c = pilot.command(t, o, depth, heading)
            if inject:
                inject(answers, o.header.stamp)
            fins_w.write(JointState(header=Header(stamp=o.header.stamp),
                                    name=["fin1", "fin2", "fin3", "fin4"], position=c))
            if k not in answered:
                answered.add(k)
                answers += 1
        if not got:
            if proc.poll() is not None:
                break
            time.sleep(0.0002)
    return answers


def run_sil(out, domain=DOMAIN, inject=None, timeout_s=10.0, extra=()):
    peer = Peer(domain, NS)
    t0 = time.monotonic()
    proc = start([xrudder_ros2(), "sil", SCENARIO, "--namespace", NS, "--domain", str(domain),
                  "--only-network", "127.0.0.1", "--out", out, "--timeout-s", str(timeout_s),
                  *extra])
    answers = fly(peer, time.monotonic() + 180.0, proc, inject)
    rc, so, se = finish(proc, 30.0)
    return rc, so, se, answers, time.monotonic() - t0


def last_row(csv):
    with open(csv) as f:
        header = f.readline().strip().split(",")
        rows = f.read().strip().split("\n")
    return dict(zip(header, map(float, rows[-1].split(",")))), len(rows)


def main():
    c = Check("ros2 sil_heading")
    with tempfile.TemporaryDirectory() as tmp:
        outs = []
        for run in range(2):
            out = os.path.join(tmp, f"run{run}")
            rc, so, se, answers, wall = run_sil(out)
            print(so, se, sep="", end="")
            print(f"  run {run}: {answers} answers, wall {wall:.2f} s (sil's own lines above)")
            c.ok(rc == 0, f"run {run}: sil exited 0 (got {rc})")
            c.ok(answers == 601, f"run {run}: 601 lockstep answers (got {answers})")
            k = counts(so)
            c.ok(k.get("malformed") == 0 and k.get("rejected") == 0,
                 f"run {run}: nothing malformed or rejected ({k})")
            outs.append(out)
        last, n = last_row(os.path.join(outs[0], "sil.csv"))
        c.ok(n == 601, f"601 rows (got {n})")
        c.ok(abs(last["time_s"] - 60.0) < 1e-9, f"ends at 60 s (got {last['time_s']})")
        c.ok(abs(last["heading_deg"] - 60.0) <= 2.0,
             f"heading 60 +- 2 deg at the end (got {last['heading_deg']:.3f})")
        c.ok(abs(last["depth_m"] - 5.0) <= 0.1,
             f"depth 5 +- 0.1 m at the end (got {last['depth_m']:.4f})")
        a = open(os.path.join(outs[0], "sil.csv"), "rb").read()
        b = open(os.path.join(outs[1], "sil.csv"), "rb").read()
        c.ok(a == b, f"two lockstep runs give identical CSV bytes ({len(a)} bytes)")
        c.ok(os.path.exists(os.path.join(outs[0], "sil-metrics.json")), "sil-metrics.json written")
        # (e) --log-format mcap: twice the same bytes, and (with the MCAP readers of
        # scripts/mcap-check.sh, XRUDDER_MCAP_PY) the CSV's values to the bit.
        mcaps = []
        for run in range(2):
            out = os.path.join(tmp, f"mcap{run}")
            rc, so, se, answers, _ = run_sil(out, extra=("--log-format", "mcap"))
            c.ok(rc == 0 and answers == 601, f"mcap run {run}: exit 0, 601 answers ({rc}, {answers})")
            c.ok(not os.path.exists(os.path.join(out, "sil.csv")), f"mcap run {run}: no CSV")
            mcaps.append(os.path.join(out, "sil.mcap"))
        if all(os.path.exists(m) for m in mcaps):
            a, b = (open(m, "rb").read() for m in mcaps)
            c.ok(a == b and a[:8] == b"\x89MCAP0\r\n",
                 f"two lockstep MCAP runs give identical bytes ({len(a)} bytes)")
            py = os.environ.get("XRUDDER_MCAP_PY")
            if py:
                check = os.path.join(ROOT, "crates", "xrudder", "tests", "mcap", "check_mcap.py")
                rc, so, se = finish(start([py, check, mcaps[0],
                                           os.path.join(outs[0], "sil.csv")]), 120.0)
                print(so, se, sep="", end="")
                c.ok(rc == 0, "the sil's MCAP decodes (mcap + mcap-ros2-support, rosbags) to "
                              "the CSV's values bit for bit")
            else:
                print("  (MCAP decode check not run: XRUDDER_MCAP_PY is not set; "
                      "scripts/ros2-tests.sh sets it)")
        else:
            c.ok(False, "the MCAP runs wrote sil.mcap")
        # (d) No peer: a clear error after the time-out, not a hang.
        t0 = time.monotonic()
        proc = start([xrudder_ros2(), "sil", SCENARIO, "--domain", str(DOMAIN + 10),
                      "--only-network", "127.0.0.1", "--out", os.path.join(tmp, "nopeer"),
                      "--timeout-s", "1.5"])
        rc, so, se = finish(proc, 20.0)
        dt = time.monotonic() - t0
        print(se, end="")
        c.ok(rc == 1, f"no peer: exit 1 (got {rc})")
        c.ok(1.5 <= dt < 10.0, f"no peer: ends after its 1.5 s time-out (took {dt:.2f} s)")
        c.ok("no ROS 2 peer answered" in se, "no peer: the error says so")
        c.ok(not os.path.exists(os.path.join(tmp, "nopeer", "sil.csv")),
             "no peer: no CSV left behind")
        # Bad flags: a usage error (exit 2) before any socket is opened.
        rc, _, se = finish(start([xrudder_ros2(), "sil", SCENARIO, "--namespace", "/a//b"]), 10.0)
        c.ok(rc == 2 and "--namespace" in se, f"bad namespace: exit 2 ({rc}, {se.strip()})")
        rc, _, se = finish(start([xrudder_ros2(), "sil", SCENARIO, "--domain", "300"]), 10.0)
        c.ok(rc == 2 and "--domain" in se, f"bad domain: exit 2 ({rc}, {se.strip()})")
    c.done()


if __name__ == "__main__":
    main()
