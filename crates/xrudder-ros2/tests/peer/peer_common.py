"""Shared helpers of the ROS 2 bridge tests: the ROS 2 message types as Cyclone DDS IDL
dataclasses (CDR by Cyclone DDS's own serialiser, independent of the bridge's hand-written
CDR), a participant on loopback without multicast, and the process helpers. Every wait is
bounded."""

import math
import os
import re
import subprocess
import sys
from dataclasses import dataclass, field

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", "..", ".."))

# Loopback, unicast discovery (no multicast on `lo` needed): Cyclone sends its SPDP to the
# well-known unicast ports of participants 0..9 on 127.0.0.1, RustDDS announces to the
# same ports on 127.0.0.1 (its "same host loopback").
os.environ["CYCLONEDDS_URI"] = (
    "<CycloneDDS><Domain id='any'><General><Interfaces>"
    "<NetworkInterface address='127.0.0.1'/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>9</MaxAutoParticipantIndex>"
    "<Peers><Peer address='127.0.0.1'/></Peers></Discovery></Domain></CycloneDDS>"
)

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
import cyclonedds.idl.types as t  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.internal import InvalidSample  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0
    w: t.float64 = 1.0


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose = field(default_factory=Pose)
    covariance: t.array[t.float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist = field(default_factory=Twist)
    covariance: t.array[t.float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass
class Imu(IdlStruct, typename="sensor_msgs::msg::dds_::Imu_"):
    header: Header = field(default_factory=Header)
    orientation: Quaternion = field(default_factory=Quaternion)
    orientation_covariance: t.array[t.float64, 9] = field(default_factory=lambda: [0.0] * 9)
    angular_velocity: Vector3 = field(default_factory=Vector3)
    angular_velocity_covariance: t.array[t.float64, 9] = field(default_factory=lambda: [0.0] * 9)
    linear_acceleration: Vector3 = field(default_factory=Vector3)
    linear_acceleration_covariance: t.array[t.float64, 9] = field(default_factory=lambda: [0.0] * 9)


@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: t.float64 = 0.0


@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str = ""
    size: t.uint32 = 0
    stride: t.uint32 = 0


@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: t.sequence[MultiArrayDimension] = field(default_factory=list)
    data_offset: t.uint32 = 0


@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: t.sequence[t.float64] = field(default_factory=list)


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header = field(default_factory=Header)
    name: t.sequence[str] = field(default_factory=list)
    position: t.sequence[t.float64] = field(default_factory=list)
    velocity: t.sequence[t.float64] = field(default_factory=list)
    effort: t.sequence[t.float64] = field(default_factory=list)


@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time = field(default_factory=Time)


QOS = Qos(Policy.Reliability.Reliable(max_blocking_time=100_000_000),
          Policy.History.KeepLast(10), Policy.Durability.Volatile)


class Peer:
    """One participant on `domain` with readers and writers of ROS 2 topics."""

    def __init__(self, domain, namespace=""):
        self.dp = DomainParticipant(domain)
        self.ns = namespace

    def _topic(self, name, typ):
        dds = "rt/" + name[1:] if name.startswith("/") else f"rt{self.ns}/{name}"
        return Topic(self.dp, dds, typ, qos=QOS)

    def reader(self, name, typ):
        return DataReader(self.dp, self._topic(name, typ), qos=QOS)

    def writer(self, name, typ):
        return DataWriter(self.dp, self._topic(name, typ), qos=QOS)


def valid(samples):
    """The samples that carry data (Cyclone also returns instance-state notices)."""
    return [s for s in samples if not isinstance(s, InvalidSample)]


def xrudder_ros2():
    exe = os.environ.get("XRUDDER_ROS2", os.path.join(ROOT, "crates", "xrudder-ros2", "target",
                                                      "release", "xrudder-ros2"))
    if not os.path.exists(exe):
        sys.exit(f"FAIL: {exe} not found (cargo build --release in crates/xrudder-ros2)")
    return exe


def counts(text):
    """The `topics: received N, malformed N, ...` counts of a bridge's summary."""
    m = re.search(r"topics: (.*)", text)
    if not m:
        return {}
    return {k: int(v) for v, k in ((kv.split()[1], kv.split()[0]) for kv in m.group(1).split(", "))}


class Check:
    """Collects failures; `done()` prints the plain closing line and exits."""

    def __init__(self, name):
        self.name = name
        self.passed = 0
        self.failed = 0

    def ok(self, cond, what):
        if cond:
            self.passed += 1
            print(f"  ok: {what}", flush=True)
        else:
            self.failed += 1
            print(f"  FAIL: {what}", flush=True)

    def done(self):
        print(f"{self.name}: {self.passed} passed, {self.failed} failed", flush=True)
        sys.exit(1 if self.failed else 0)


def start(args):
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(proc, timeout):
    """Wait for proc (killing it after `timeout` s): (returncode, stdout, stderr)."""
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        return None, out, err
    return proc.returncode, out, err


# The X-tail of vehicles/paper-xrudder.toml: fin_i = dr + S[i] ds + P[i] dp.
S = (1.0, -1.0, 1.0, -1.0)
P = (1.0, 1.0, -1.0, -1.0)


def fins_of(dr, ds, dp=0.0):
    return [dr + S[i] * ds + P[i] * dp for i in range(4)]


def virtual_of(fins):
    return sum(fins) / 4.0, sum(S[i] * fins[i] for i in range(4)) / 4.0


def wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def ned_of_odometry(o):
    """(north, east, down, roll, pitch, yaw, u, v, w, p, q, r) of an Odometry (ENU/FLU),
    written here independently of the bridge: R_ned_frd = T R_enu_flu F with
    T = [[0,1,0],[1,0,0],[0,0,-1]] and F = diag(1,-1,-1)."""
    q = o.pose.pose.orientation
    x, y, z, w = q.x, q.y, q.z, q.w
    r = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    # T R F: swap rows 0 and 1 and negate row 2; negate columns 1 and 2.
    tr = [r[1], r[0], [-v for v in r[2]]]
    m = [[row[0], -row[1], -row[2]] for row in tr]
    roll = math.atan2(m[2][1], m[2][2])
    pitch = -math.asin(max(-1.0, min(1.0, m[2][0])))
    yaw = math.atan2(m[1][0], m[0][0])
    p = o.pose.pose.position
    lin, ang = o.twist.twist.linear, o.twist.twist.angular
    return (p.y, p.x, -p.z, roll, pitch, yaw, lin.x, -lin.y, -lin.z, ang.x, -ang.y, -ang.z)


def odometry_of_ned(stamp, n, e, d, roll, pitch, yaw, u, v, w, p, q, r):
    """An Odometry (ENU/FLU) of a NED/FRD state, the inverse of `ned_of_odometry`."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    # q_ned_frd (w, x, y, z), ZYX.
    qw = cr * cp * cy + sr * sp * sy
    qx = sr * cp * cy - cr * sp * sy
    qy = cr * sp * cy + sr * cp * sy
    qz = cr * cp * sy - sr * sp * cy
    # q_enu_flu = q_enu_ned * q_ned_frd * q_frd_flu, q_enu_ned = (0, 1/sqrt2, 1/sqrt2, 0)
    # (w, x, y, z), q_frd_flu = (0, 1, 0, 0).
    def mul(a, b):
        aw, ax, ay, az = a
        bw, bx, by, bz = b
        return (aw * bw - ax * bx - ay * by - az * bz,
                aw * bx + ax * bw + ay * bz - az * by,
                aw * by - ax * bz + ay * bw + az * bx,
                aw * bz + ax * by - ay * bx + az * bw)
    h = math.sqrt(0.5)
    qe = mul(mul((0.0, h, h, 0.0), (qw, qx, qy, qz)), (0.0, 1.0, 0.0, 0.0))
    if qe[0] < 0:
        qe = tuple(-c for c in qe)
    return Odometry(
        header=Header(stamp=stamp, frame_id="odom"), child_frame_id="base_link",
        pose=PoseWithCovariance(pose=Pose(position=Point(x=e, y=n, z=-d),
                                          orientation=Quaternion(x=qe[1], y=qe[2], z=qe[3], w=qe[0]))),
        twist=TwistWithCovariance(twist=Twist(linear=Vector3(x=u, y=-v, z=-w),
                                              angular=Vector3(x=p, y=-q, z=-r))))
