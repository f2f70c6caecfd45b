"""Independent reader of an urbanscan MCAP bag: the `mcap` and `mcap-ros2-support` packages
decode every message; the LaserScan messages are compared with the Parquet rows of the
same scenario (read with pyarrow).

Usage: python read_mcap.py FILE.mcap SCANS.parquet...  (prints JSON)
"""

import json
import math
import sys

import pyarrow.parquet as pq
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main():
    path, shards = sys.argv[1], sys.argv[2:]
    rows = []
    for shard in shards:
        rows.extend(pq.read_table(shard).to_pylist())
    rows.sort(key=lambda r: r["frame"])

    topics = {}
    schemas = {}
    scans = []
    tf = []
    tf_static = []
    objects = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        profile = reader.get_header().profile
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            topics[channel.topic] = topics.get(channel.topic, 0) + 1
            schemas[channel.topic] = [schema.name, schema.encoding, channel.message_encoding]
            if channel.topic == "/scan":
                scans.append((message.log_time, decoded))
            elif channel.topic == "/tf":
                tf.append(decoded)
            elif channel.topic == "/tf_static":
                tf_static.append(decoded)
            elif channel.topic == "/ground_truth/objects":
                objects.append(decoded)

    mismatches = []

    def check(i, what, ok):
        if not ok and len(mismatches) < 20:
            mismatches.append(f"scan {i}: {what}")

    for i, ((log_time, msg), row) in enumerate(zip(scans, rows)):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        check(i, f"stamp {stamp} vs {row['stamp']}", abs(stamp - row["stamp"]) < 1e-9)
        check(i, "log_time", abs(log_time * 1e-9 - row["stamp"]) < 1e-9)
        check(i, "frame_id", msg.header.frame_id == "laser")
        for field in ("angle_min", "angle_max", "angle_increment", "time_increment",
                      "scan_time", "range_min", "range_max"):
            check(i, field, getattr(msg, field) == row[field])
        ranges = list(msg.ranges)
        check(i, "range count", len(ranges) == len(row["ranges"]))
        check(i, "ranges", all(
            (math.isinf(a) and math.isinf(b)) or a == b for a, b in zip(ranges, row["ranges"])
        ))
        check(i, "intensities", len(msg.intensities) == 0)
    for i, (t, row) in enumerate(zip(tf, rows)):
        tr = t.transforms[0]
        check(i, "tf frames", tr.header.frame_id == "map" and tr.child_frame_id == "base_link")
        check(i, "tf stamp", abs(tr.header.stamp.sec + tr.header.stamp.nanosec * 1e-9 - row["stamp"]) < 1e-9)
        # base_link → laser is the mount; yaw of base_link equals the sensor's yaw here
        # (mount yaw 0), and the laser is ahead of base_link along the heading.
        q = tr.transform.rotation
        yaw = 2 * math.atan2(q.z, q.w)
        check(i, "tf yaw", abs(math.remainder(yaw - row["sensor_yaw"], 2 * math.pi)) < 1e-9)
    object_counts = [len(o.objects) for o in objects]
    first_object = None
    for o in objects:
        if o.objects:
            ob = o.objects[0]
            first_object = {
                "instance_id": ob.instance_id, "class_id": ob.class_id,
                "class_name": ob.class_name, "x": ob.x, "moving": ob.moving, "beams": ob.beams,
            }
            break
    static = tf_static[0].transforms[0] if tf_static else None
    json.dump({
        "profile": profile,
        "topics": topics,
        "schemas": schemas,
        "scans": len(scans),
        "parquet_rows": len(rows),
        "mismatches": mismatches,
        "object_counts": object_counts,
        "first_object": first_object,
        "tf_static": None if static is None else {
            "parent": static.header.frame_id, "child": static.child_frame_id,
            "x": static.transform.translation.x,
        },
    }, sys.stdout)


if __name__ == "__main__":
    main()
