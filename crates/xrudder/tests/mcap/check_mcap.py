"""Decode an xrudder MCAP log with two independent readers and compare every value to the CSV.

Usage: check_mcap.py LOG.mcap LOG.csv

1. `mcap` + `mcap-ros2-support`: the ROS 2 decoder built from the schema text in the file.
2. `rosbags`: its rosbag2 reader opens the .mcap file, its type system parses the same
   `ros2msg` definition and its own CDR deserializer decodes each message.

Both must give, row by row, the CSV's columns (names and order) and values to the bit (the
CSV's numbers are shortest round-trip text, so float() gives back the run's doubles), with
each message's log time the row's time_s in ns. Exits 1 with a message on any difference.
"""

import csv
import math
import struct
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

TOPIC = "/xrudder/log"
TYPE = "xrudder_msgs/msg/Row"


def bits(v):
    return struct.pack("<d", v)


def same(a, b):
    return bits(a) == bits(b) or (math.isnan(a) and math.isnan(b))


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(v) for v in r] for r in rows[1:]]


def via_mcap(path, names):
    out = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2", header
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert channel.topic == TOPIC and channel.message_encoding == "cdr", channel
            assert schema.name == TYPE and schema.encoding == "ros2msg", schema
            fields = [
                line.split()[1]
                for line in schema.data.decode().splitlines()
                if line and not line.startswith("#")
            ]
            if fields != names:
                sys.exit(f"the schema's fields {fields} are not the CSV's columns {names}")
            out.append((message.log_time, [getattr(decoded, n) for n in names]))
    return out


def via_rosbags(path, names):
    out = []
    store = get_typestore(Stores.EMPTY)
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == TOPIC]
        assert len(conns) == 1, reader.connections
        conn = conns[0]
        assert conn.msgtype == TYPE, conn.msgtype
        store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        for c, t, raw in reader.messages(connections=conns):
            msg = store.deserialize_cdr(raw, c.msgtype)
            out.append((t, [getattr(msg, n) for n in names]))
    return out


def compare(label, got, names, rows):
    if len(got) != len(rows):
        sys.exit(f"{label}: {len(got)} messages, the CSV has {len(rows)} rows")
    t_col = names.index("time_s")
    for i, ((t, vals), row) in enumerate(zip(got, rows)):
        if t != round(row[t_col] * 1e9):
            sys.exit(f"{label}: row {i}: log time {t} ns, time_s {row[t_col]!r}")
        for n, a, b in zip(names, vals, row):
            if not same(a, b):
                sys.exit(f"{label}: row {i}, {n}: {a!r} in the MCAP, {b!r} in the CSV")
    return len(rows) * len(names)


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: check_mcap.py LOG.mcap LOG.csv")
    mcap_path, csv_path = sys.argv[1], sys.argv[2]
    names, rows = read_csv(csv_path)
    n = compare("mcap-ros2-support", via_mcap(mcap_path, names), names, rows)
    compare("rosbags", via_rosbags(mcap_path, names), names, rows)
    print(f"{mcap_path}: {len(rows)} rows x {len(names)} columns = {n} values equal the CSV's "
          "(mcap-ros2-support and rosbags)")


if __name__ == "__main__":
    main()
