"""Shared helpers of the pymavlink peer tests (loopback only, bounded in time)."""

import os
import re
import socket
import struct
import subprocess
import sys
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

mavutil.set_dialect("common")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", "..", ".."))


def xrudder():
    """The xrudder binary built with --features mavlink (XRUDDER overrides)."""
    exe = os.environ.get("XRUDDER", os.path.join(ROOT, "target", "release", "xrudder"))
    if not os.path.exists(exe):
        sys.exit(f"FAIL: {exe} not found (cargo build --release -p xrudder-cli --features mavlink)")
    return exe


def free_port():
    """A free UDP port on 127.0.0.1."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def f32(v):
    """v rounded to float32 (what a MAVLink float field carries)."""
    return struct.unpack("<f", struct.pack("<f", v))[0]


def f32_bits(v):
    return struct.unpack("<I", struct.pack("<f", v))[0]


def connect(url, system=255):
    return mavutil.mavlink_connection(url, source_system=system, source_component=190, dialect="common")


def counts(text):
    """The `link: k=v ...` counts of a bridge's summary."""
    m = re.search(r"link: (.*)", text)
    if not m:
        return {}
    return {k: int(v) for k, v in (kv.split("=") for kv in m.group(1).split())}


class Check:
    """Collects failures; `done()` prints the plain closing line and exits."""

    def __init__(self, name):
        self.name = name
        self.passed = 0
        self.failed = 0

    def ok(self, cond, what):
        if cond:
            self.passed += 1
            print(f"  ok: {what}")
        else:
            self.failed += 1
            print(f"  FAIL: {what}")

    def done(self):
        print(f"{self.name}: {self.passed} passed, {self.failed} failed")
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


# The X-tail of vehicles/paper-xrudder.toml: fin_i = dr + S[i] ds + P[i] dp (the
# pseudo-inverse of the paper's T = 1/4 [[1,1,1,1],[1,-1,1,-1],[1,1,-1,-1]]).
S = (1.0, -1.0, 1.0, -1.0)
P = (1.0, 1.0, -1.0, -1.0)


def fins_of(dr, ds, dp=0.0):
    return [dr + S[i] * ds + P[i] * dp for i in range(4)]


def virtual_of(fins):
    dr = sum(fins) / 4.0
    ds = sum(S[i] * fins[i] for i in range(4)) / 4.0
    return dr, ds


def wrap(a):
    import math

    return (a + math.pi) % (2.0 * math.pi) - math.pi
