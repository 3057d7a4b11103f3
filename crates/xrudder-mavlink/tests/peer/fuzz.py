"""Test (c): a fuzzed stream to both bridges: random bytes, truncated frames, bad CRCs,
unknown message ids, out-of-order sequence numbers, MAVLink 1 frames, unknown
incompatibility flags, stale time stamps and message types a bridge does not use, before
every valid answer or state. Each kind must be counted and ignored: the SIL's fuzzed run
gives the clean run's CSV bytes, and the autopilot's commands still equal the replay bit for
bit. Seeded, loopback only, bounded in time."""

import os
import random
import struct
import sys
import tempfile

from peer_common import Check, counts, mavlink2

import autopilot_plant
import sil_heading

KINDS = ["random", "truncated", "bad_crc", "unknown_id", "out_of_order", "v1", "flags",
         "stale", "unexpected"]


class Fuzzer:
    def __init__(self, seed, valid):
        """`valid(conn, k, t)`: a frame the bridge would act on if it got through."""
        self.rng = random.Random(seed)
        self.valid = valid
        self.sent = {k: 0 for k in KINDS}
        self.random_bytes = 0

    def packed(self, conn, msg, seq=None):
        saved = conn.mav.seq
        if seq is not None:
            conn.mav.seq = seq % 256
        buf = bytearray(msg.pack(conn.mav))
        conn.mav.seq = saved if seq is not None else (saved + 1) % 256
        return buf

    def __call__(self, conn, k, t=None):
        kind = KINDS[k % len(KINDS)]
        self.sent[kind] += 1
        rng = self.rng
        if kind == "random":
            n = rng.randint(1, 300)
            # No start bytes, so every byte is junk to the decoder.
            data = bytes(rng.choice([b for b in range(256) if b not in (0xFD, 0xFE)]) for _ in range(n))
            self.random_bytes += n
        elif kind == "truncated":
            buf = self.packed(conn, self.valid(conn, k, t))
            data = bytes(buf[: rng.randint(1, len(buf) - 1)])
        elif kind == "bad_crc":
            buf = self.packed(conn, self.valid(conn, k, t))
            buf[-1] ^= 0x5A
            data = bytes(buf)
        elif kind == "unknown_id":
            payload = bytes(rng.randrange(256) for _ in range(8))
            hdr = bytes([0xFD, len(payload), 0, 0, conn.mav.seq, conn.mav.srcSystem, conn.mav.srcComponent,
                         0x39, 0x30, 0x0F])  # message id 0x0F3039: not in the common dialect
            data = hdr + payload + b"\x12\x34"
        elif kind == "out_of_order":
            data = bytes(self.packed(conn, self.valid(conn, k, t), seq=conn.mav.seq - 10))
        elif kind == "v1":
            data = bytes([0xFE, 4, 0, 1, 1, 0, 1, 2, 3, 4, 0xAA, 0xBB])
        elif kind == "flags":
            buf = self.packed(conn, self.valid(conn, k, t))
            buf[2] = 0x04  # an incompatibility flag nobody defines
            data = bytes(buf)
        elif kind == "stale":
            data = bytes(self.packed(conn, self.valid(conn, k, t, stale=True)))
        else:  # a valid message of a type the bridge does not use
            data = bytes(self.packed(conn, mavlink2.MAVLink_manual_control_message(1, 100, 200, 300, 400, 0)))
        conn.write(data)


def check_counts(c, name, n, f, stale_kind=True):
    s = f.sent
    c.ok(n.get("junk_bytes", 0) >= f.random_bytes, f"{name}: random bytes counted as junk ({n.get('junk_bytes')} >= {f.random_bytes})")
    c.ok(n.get("truncated", 0) >= s["truncated"], f"{name}: truncated frames counted ({n.get('truncated')} >= {s['truncated']})")
    c.ok(n.get("bad_crc", 0) >= s["bad_crc"], f"{name}: bad CRCs counted ({n.get('bad_crc')} >= {s['bad_crc']})")
    c.ok(n.get("unknown_id", 0) == s["unknown_id"], f"{name}: unknown ids counted ({n.get('unknown_id')} == {s['unknown_id']})")
    c.ok(n.get("out_of_order", 0) == s["out_of_order"], f"{name}: out-of-order frames counted ({n.get('out_of_order')} == {s['out_of_order']})")
    c.ok(n.get("unsupported", 0) >= s["v1"] + s["flags"], f"{name}: v1 and unknown-flag frames counted ({n.get('unsupported')} >= {s['v1'] + s['flags']})")
    c.ok(n.get("unexpected", 0) == s["unexpected"], f"{name}: unused message types counted ({n.get('unexpected')} == {s['unexpected']})")
    if stale_kind:
        c.ok(n.get("stale", 0) >= s["stale"], f"{name}: stale time stamps counted ({n.get('stale')} >= {s['stale']})")


def sil_valid(conn, k, t_us, stale=False):
    """An actuator message that would change the run: full controls, for this period (or
    the one before)."""
    t = t_us - 100000 if stale else t_us
    return mavlink2.MAVLink_hil_actuator_controls_message(max(t, 0), [1.0] * 4 + [0.0] * 12, 32, 1)


def main():
    c = Check("fuzz")
    with tempfile.TemporaryDirectory() as tmp:
        clean = os.path.join(tmp, "clean")
        rc, so, se, answers, wall = sil_heading.run_sil(clean)
        c.ok(rc == 0, f"sil clean run (rc {rc})")
        fz = Fuzzer(15, sil_valid)
        fuzzed = os.path.join(tmp, "fuzzed")
        rc, so, se, answers, wall = sil_heading.run_sil(fuzzed, inject=fz)
        print(so, se, sep="", end="")
        c.ok(rc == 0, f"sil under fuzz completed (rc {rc}, {answers} answers, {wall:.2f} s)")
        a = open(os.path.join(clean, "sil.csv"), "rb").read()
        b = open(os.path.join(fuzzed, "sil.csv"), "rb").read() if rc == 0 else b""
        c.ok(a == b, "sil: the fuzzed run's CSV equals the clean run's, byte for byte")
        check_counts(c, "sil", counts(so), fz)

    state = {"t": 0}

    def ap_valid(conn, k, t=None, stale=False):
        # An ATTITUDE with the next state's time stamp (or an old one) and absurd values.
        t_ms = 100 * (k + 1)
        if stale:
            t_ms = max(100 * k, 1) if k > 0 else 0
        return mavlink2.MAVLink_attitude_message(t_ms, 1.0, -1.0, 3.0, 2.0, 2.0, 2.0)

    fa = Fuzzer(16, ap_valid)
    # The checks of test (b) run under fuzz (commands equal the replay bit for bit).
    c2, n, so = autopilot_plant.main(fuzz=fa)
    # At k = 0 a "stale" attitude for t = 0 is older than nothing: it is taken, then
    # replaced by the real one of the same pair (no call). Count the others.
    check_counts(c2, "autopilot", n, fa, stale_kind=False)
    c2.ok(n.get("stale", 0) >= fa.sent["stale"] - 1, f"autopilot: stale time stamps counted ({n.get('stale')} >= {fa.sent['stale'] - 1})")
    c.passed += c2.passed
    c.failed += c2.failed
    c.done()


if __name__ == "__main__":
    main()
