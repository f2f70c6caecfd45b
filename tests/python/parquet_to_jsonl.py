"""Independent converter of `urbanscan simulate`'s scans.parquet (pyarrow) to the JSON-lines
recording format of `urbanscan detect` (`stamp`, `angle_min`, `angle_increment`,
`time_increment`, `range_min`, `range_max`, `ranges` with null for no return).

Usage: parquet_to_jsonl.py SCANS.parquet OUT.jsonl. Prints the number of scans written.
"""
import json
import math
import sys

import pyarrow.parquet as pq

table = pq.read_table(sys.argv[1]).to_pylist()
with open(sys.argv[2], "w") as out:
    for row in table:
        ranges = [None if r is None or not math.isfinite(r) else r for r in row["ranges"]]
        out.write(json.dumps({
            "stamp": row["stamp"],
            "angle_min": row["angle_min"],
            "angle_increment": row["angle_increment"],
            "time_increment": row["time_increment"],
            "range_min": row["range_min"],
            "range_max": row["range_max"],
            "ranges": ranges,
        }) + "\n")
print(len(table))
