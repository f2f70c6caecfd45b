"""Independent writer of ROS 2 bags: `mcap-ros2-support` writes `sensor_msgs/msg/LaserScan`
messages (the message definition as ROS 2 ships it, with its dependencies), interleaved with
messages of another topic and with transforms (`/tf_static` base_link → front_laser, `/tf`
odom → base_link from the second scan on), so that urbanscan's MCAP reader is checked against bags it did
not write.

Usage: python write_mcap.py OUT.mcap COMPRESSION  (COMPRESSION: zstd or none; chunked, as
`ros2 bag record` writes)
Prints JSON: the scans written, topic and values, for the test to compare.
"""

import json
import math
import struct
import sys

from mcap.writer import CompressionType
from mcap_ros2.writer import Writer

LASER_SCAN = """\
std_msgs/Header header
float32 angle_min
float32 angle_max
float32 angle_increment
float32 time_increment
float32 scan_time
float32 range_min
float32 range_max
float32[] ranges
float32[] intensities
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""

STRING = "string data\n"

TF_MESSAGE = """\
geometry_msgs/TransformStamped[] transforms
================================================================================
MSG: geometry_msgs/TransformStamped
std_msgs/Header header
string child_frame_id
Transform transform
================================================================================
MSG: geometry_msgs/Transform
Vector3 translation
Quaternion rotation
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
================================================================================
MSG: geometry_msgs/Quaternion
float64 x 0
float64 y 0
float64 z 0
float64 w 1
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""

MOUNT = (1.2, 0.0, 0.4)  # base_link -> front_laser: 1.2 m forward, 0.4 m up, no rotation


def transform(sec, nanosec, parent, child, x, y, z, yaw):
    return {
        "header": {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": parent},
        "child_frame_id": child,
        "transform": {
            "translation": {"x": x, "y": y, "z": z},
            "rotation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)},
        },
    }


def f32(x):
    """The value as a float32 holds it (what the reader must give back)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def main():
    path, compression = sys.argv[1], sys.argv[2]
    compression = {"zstd": CompressionType.ZSTD, "none": CompressionType.NONE}[compression]
    written = []
    with open(path, "wb") as f:
        writer = Writer(f, compression=compression, chunk_size=4096)
        scan = writer.register_msgdef("sensor_msgs/msg/LaserScan", LASER_SCAN)
        text = writer.register_msgdef("std_msgs/msg/String", STRING)
        tf = writer.register_msgdef("tf2_msgs/msg/TFMessage", TF_MESSAGE)
        static = {"transforms": [transform(1_700_000_000, 0, "base_link", "front_laser", *MOUNT, 0.0)]}
        writer.write_message("/tf_static", tf, static, log_time=1_700_000_000_000_000_000)
        beams = 181
        for i in range(6):
            sec, nanosec = 1_700_000_000 + i // 4, (i % 4) * 250_000_000 + 17
            ranges = []
            for k in range(beams):
                if k % 37 == 5:
                    ranges.append(math.inf)  # no return (REP 117)
                elif k % 53 == 7:
                    ranges.append(math.nan)  # invalid
                elif k % 61 == 3:
                    ranges.append(-math.inf)  # too close
                else:
                    ranges.append(f32(2.0 + 0.01 * k + 0.5 * i))
            msg = {
                "header": {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": "front_laser"},
                "angle_min": -math.pi / 2,
                "angle_max": math.pi / 2,
                "angle_increment": math.pi / 180,
                "time_increment": 1.0 / 75 / 360,
                "scan_time": 1.0 / 75,
                "range_min": 0.1,
                "range_max": 80.0,
                "ranges": ranges,
                "intensities": [float(k % 7) for k in range(beams)],
            }
            t = sec * 1_000_000_000 + nanosec
            # Odometry from the second scan on: odom -> base_link, then the scan.
            odometry = None
            if i > 0:
                bx, by, byaw = 0.5 * i, 0.1 * i, 0.05 * i
                moved = {"transforms": [transform(sec, nanosec, "odom", "base_link", bx, by, 0.0, byaw)]}
                writer.write_message("/tf", tf, moved, log_time=t, publish_time=t)
                odometry = [
                    bx + math.cos(byaw) * MOUNT[0] - math.sin(byaw) * MOUNT[1],
                    by + math.sin(byaw) * MOUNT[0] + math.cos(byaw) * MOUNT[1],
                    byaw,
                ]
            writer.write_message("/front/scan", scan, msg, log_time=t, publish_time=t)
            writer.write_message("/chatter", text, {"data": f"scan {i}"}, log_time=t, publish_time=t)
            written.append(
                {
                    "stamp_sec": sec,
                    "stamp_nanosec": nanosec,
                    "angle_min": f32(-math.pi / 2),
                    "angle_increment": f32(math.pi / 180),
                    "time_increment": f32(1.0 / 75 / 360),
                    "range_min": f32(0.1),
                    "range_max": f32(80.0),
                    "odometry": odometry,
                    "ranges": [
                        r if math.isfinite(r) else ("nan" if math.isnan(r) else ("inf" if r > 0 else "-inf"))
                        for r in ranges
                    ],
                }
            )
        writer.finish()
    json.dump({"topic": "/front/scan", "scans": written}, sys.stdout)


if __name__ == "__main__":
    main()
