"""Test (c): malformed CDR, wrong types and unexpected samples on the bridges' topics are
counted and dropped, and the bridges keep running: `sil` flies the heading step to its end
with junk on `fins`, and `autopilot` answers every state with junk on `odom` and
`setpoint`. Loopback only; every wait is bounded."""

import math
import os
import tempfile
from dataclasses import dataclass

import cyclonedds.idl.types as t
from cyclonedds.core import Policy, Qos
from cyclonedds.idl import IdlStruct
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic

import autopilot_plant
import sil_heading
from peer_common import QOS, Check, Float64, Header, JointState, counts


@dataclass
class ShortJointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    """The right type name with a body of 5 bytes: truncated CDR."""
    junk: t.array[t.uint8, 5]


@dataclass
class ShortOdometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    """The right type name: a header and then a string length far beyond the sample."""
    sec: t.int32
    nanosec: t.uint32
    length: t.uint32


@dataclass
class ShortPose(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    sec: t.int32
    nanosec: t.uint32


XCDR2 = Qos(*QOS, Policy.DataRepresentation(use_xcdrv2_representation=True))


def writer(peer, name, typ, qos=QOS):
    dds = f"rt{peer.ns}/{name}"
    return DataWriter(peer.dp, Topic(peer.dp, dds, typ, qos=QOS), qos=qos)


def main():
    c = Check("ros2 fuzz")
    sent = {"malformed": 0, "rejected": 0, "stale": 0, "xcdr2": 0, "wrong_type": 0}
    writers = {}
    done = set()

    def sil_inject(k, stamp):
        if k in done:  # a repeated state: inject once per period
            return
        done.add(k)
        if not writers:
            peer = sil_heading.Peer(sil_heading.DOMAIN + 2, sil_heading.NS)
            writers["peer"] = peer
            writers["short"] = writer(peer, "fins", ShortJointState)
            writers["float"] = writer(peer, "fins", Float64)
            writers["xcdr2"] = writer(peer, "fins", JointState, XCDR2)
            writers["js"] = writer(peer, "fins", JointState)
        if k % 50 == 10:
            writers["short"].write(ShortJointState(junk=[1, 2, 3, 4, 5]))
            sent["malformed"] += 1
            # Another type on the topic: DDS matches writers and readers by type name, so
            # Cyclone never sends it to the bridge (were it delivered, it would not decode).
            writers["float"].write(Float64(data=math.pi))
            sent["wrong_type"] += 1
            # Three positions: decodes, refused.
            writers["js"].write(JointState(header=Header(stamp=stamp), position=[0.0] * 3))
            sent["rejected"] += 1
            # Another time's command: stale.
            old = type(stamp)(sec=stamp.sec + 1000, nanosec=0)
            writers["js"].write(JointState(header=Header(stamp=old), position=[0.0] * 4))
            sent["stale"] += 1
            # XCDR2 instead of plain CDR: the bridge's readers ask for XCDR1 (RustDDS's
            # default data representation), so DDS does not match this writer; were it
            # delivered, the encapsulation would be counted as malformed. Stamped another
            # time so that it can never be taken as a command.
            writers["xcdr2"].write(JointState(header=Header(stamp=old), position=[0.0] * 4))
            sent["xcdr2"] += 1

    with tempfile.TemporaryDirectory() as tmp:
        rc, so, se, answers, wall = sil_heading.run_sil(os.path.join(tmp, "fuzz"),
                                                        domain=sil_heading.DOMAIN + 2,
                                                        inject=sil_inject)
        print(so, se, sep="", end="")
        c.ok(rc == 0 and answers == 601, f"sil flies to the end with junk on fins (rc {rc}, {answers} answers)")
        n = counts(so)
        print(f"  junk sent on fins: {sent}")
        # Every junk sample is counted once (the last injection is 40 periods before the end,
        # so none is still in flight); the XCDR2 writer is not matched (see above).
        c.ok(n.get("malformed") == sent["malformed"],
             f"truncated samples counted as malformed ({n})")
        c.ok(n.get("rejected") == sent["rejected"], f"three-fin commands counted as rejected ({n})")
        c.ok(n.get("stale") == sent["stale"], f"other times' commands counted as stale ({n})")
        c.ok(n.get("received") == 601 + sent["malformed"] + sent["rejected"] + sent["stale"],
             f"received = answers + junk ({n})")
        last, _ = sil_heading.last_row(os.path.join(tmp, "fuzz", "sil.csv"))
        c.ok(abs(last["heading_deg"] - 60.0) <= 2.0 and abs(last["depth_m"] - 5.0) <= 0.1,
             f"and still reaches 60 deg at 5 m ({last['heading_deg']:.3f} deg, {last['depth_m']:.4f} m)")

    ap = {"sent": 0}

    def ap_fuzz(peer, k):
        if len(ap) == 1:
            ap["odom"] = writer(peer, "odom", ShortOdometry)
            ap["float"] = writer(peer, "odom", Float64)
            ap["sp"] = writer(peer, "setpoint", ShortPose)
        if k % 50 == 25:
            ap["odom"].write(ShortOdometry(sec=1, nanosec=0, length=0x7FFFFFFF))
            ap["float"].write(Float64(data=1.0))  # another type: not matched (see above)
            ap["sp"].write(ShortPose(sec=1, nanosec=0))
            ap["sent"] += 2

    c2, n, so = autopilot_plant.main(fuzz=ap_fuzz, domain=autopilot_plant.DOMAIN + 2)
    c.passed += c2.passed
    c.failed += c2.failed
    c.ok(n.get("malformed") == ap["sent"],
         f"autopilot: {ap['sent']} junk odometry and setpoint samples counted as malformed ({n})")
    c.done()


if __name__ == "__main__":
    main()
