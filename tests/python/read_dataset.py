"""Independent reader of an urbanscan dataset: pyarrow opens every Parquet shard listed in
manifest.json and reports its rows, columns and frame range, plus files on disk.

Usage: python read_dataset.py DATASET_DIR  (prints JSON)
"""

import json
import os
import sys

import pyarrow.parquet as pq


def main():
    directory = sys.argv[1]
    with open(os.path.join(directory, "manifest.json")) as f:
        manifest = json.load(f)
    files = {}
    for scenario in manifest["scenarios"]:
        for name in scenario["scans"] + scenario["objects"]:
            table = pq.read_table(os.path.join(directory, name))
            frames = table["frame"].to_pylist()
            files[name] = {
                "rows": table.num_rows,
                "columns": table.column_names,
                "first_frame": min(frames) if frames else None,
                "last_frame": max(frames) if frames else None,
            }
    parquet_on_disk = sorted(n for n in os.listdir(directory) if n.endswith(".parquet"))
    json.dump({"files": files, "parquet_on_disk": parquet_on_disk}, sys.stdout)


if __name__ == "__main__":
    main()
