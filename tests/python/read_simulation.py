"""Independent reader of `urbanscan simulate` output (pyarrow + hashlib).

Reads DIR/scans.parquet, DIR/objects.parquet and DIR/manifest.json, checks them against
each other and prints a JSON summary on stdout for the Rust test to compare with the
simulator's own values. Exits non-zero with a message on the first inconsistency.
"""
import hashlib
import json
import math
import sys

import pyarrow.parquet as pq

SCAN_COLUMNS = {
    "frame": "uint64", "stamp": "double", "angle_min": "float", "angle_increment": "float",
    "time_increment": "float", "scan_time": "float", "range_min": "float", "range_max": "float",
    "ranges": "list<item: float>", "true_ranges": "list<item: float>",
    "class_id": "list<item: uint8>", "instance_id": "list<item: uint32>",
    "moving": "list<item: bool>", "sensor_x": "double", "sensor_y": "double",
    "sensor_yaw": "double",
}
OBJECT_COLUMNS = {
    "frame": "uint64", "instance_id": "uint32", "class_id": "uint8", "x": "double",
    "y": "double", "yaw": "double", "length": "double", "width": "double", "vx": "double",
    "vy": "double", "speed": "double", "moving": "bool", "beams": "uint32",
    "visible_fraction": "double",
}


def fail(msg):
    print(msg, file=sys.stderr)
    sys.exit(1)


def main(d):
    manifest = json.load(open(f"{d}/manifest.json"))
    for name, digest in manifest["files"].items():
        actual = hashlib.sha256(open(f"{d}/{name}", "rb").read()).hexdigest()
        if actual != digest:
            fail(f"{name}: sha256 {actual} != manifest {digest}")
    scans = pq.read_table(f"{d}/scans.parquet")
    objects = pq.read_table(f"{d}/objects.parquet")
    for table, want, name in ((scans, SCAN_COLUMNS, "scans"), (objects, OBJECT_COLUMNS, "objects")):
        types = {f.name: str(f.type) for f in table.schema}
        for col, t in want.items():
            if types.get(col) != t:
                fail(f"{name}.parquet: column {col} has type {types.get(col)}, want {t}")
    if scans.num_rows != manifest["frames"]:
        fail(f"scans rows {scans.num_rows} != manifest frames {manifest['frames']}")
    if objects.num_rows != manifest["object_rows"]:
        fail(f"objects rows {objects.num_rows} != manifest object_rows {manifest['object_rows']}")
    rows = scans.to_pylist()
    beams = manifest["sensor"]["beams"]
    config = manifest["sensor"]["config"]
    spurious = 0
    frames = []
    for i, r in enumerate(rows):
        if r["frame"] != i:
            fail(f"row {i}: frame {r['frame']}")
        for col in ("ranges", "true_ranges", "class_id", "instance_id", "moving"):
            if len(r[col]) != beams:
                fail(f"row {i}: {col} has {len(r[col])} values, want {beams}")
        for j, (rng, cls, inst) in enumerate(zip(r["ranges"], r["class_id"], r["instance_id"])):
            if cls == 0 and inst != 0:
                fail(f"row {i} beam {j}: class 0 with instance {inst}")
            if cls == 0 and not math.isinf(rng):
                # Only a spurious return of the Lms noise model has a range and no
                # surface: within [range_min, spurious_max_range], never mixed or moving.
                if config["noise_model"] != "Lms":
                    fail(f"row {i} beam {j}: no surface but range {rng}")
                top = config["noise"]["spurious_max_range"] + 0.01
                if not (config["range_min"] - 0.01 <= rng <= top):
                    fail(f"row {i} beam {j}: spurious range {rng} outside its interval")
                if r["mixed"][j] or r["moving"][j]:
                    fail(f"row {i} beam {j}: a spurious return labelled mixed or moving")
                spurious += 1
        frames.append({
            "frame": r["frame"],
            "stamp": r["stamp"],
            "finite_returns": sum(1 for x in r["ranges"] if math.isfinite(x)),
            "range_sum": sum(x for x in r["ranges"] if math.isfinite(x)),
            "moving_beams": sum(1 for m in r["moving"] if m),
            "sensor": [r["sensor_x"], r["sensor_y"], r["sensor_yaw"]],
        })
    objs = objects.to_pylist()
    per_frame_objects = {}
    for o in objs:
        per_frame_objects[o["frame"]] = per_frame_objects.get(o["frame"], 0) + 1
        if not 0.0 <= o["visible_fraction"] <= 1.0:
            fail(f"object {o['instance_id']} frame {o['frame']}: visible_fraction {o['visible_fraction']}")
    print(json.dumps({
        "frames": frames,
        "spurious": spurious,
        "objects_per_frame": {str(k): v for k, v in sorted(per_frame_objects.items())},
        "classes": manifest["classes"],
    }))


if __name__ == "__main__":
    main(sys.argv[1])
