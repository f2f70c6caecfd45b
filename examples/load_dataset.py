#!/usr/bin/env python3
"""Load an urbanscan dataset with pyarrow and print its class statistics.

Usage: python examples/load_dataset.py DATASET_DIR [--split train|val|test] [--json]

Reads manifest.json, then every Parquet shard of the scenarios (of one split, or all),
and counts per class: beams whose true ray hits the class, returns (those beams with a
finite measured range), object rows, moving object rows and the moving fraction. These
are the figures of the dataset card (README.md), computed here from the data alone.
Needs only pyarrow.
"""

import argparse
import json
import math
import os
import sys

import pyarrow.compute as pc
import pyarrow.parquet as pq


def class_statistics(directory, split=None):
    with open(os.path.join(directory, "manifest.json")) as f:
        manifest = json.load(f)
    classes = {int(k): v for k, v in manifest["classes"].items()}
    stats = {
        key: {name: 0 for name in classes.values()}
        for key in ("beams", "returns", "object_rows", "moving_object_rows")
    }
    scenarios = [s for s in manifest["scenarios"] if split is None or s["split"] == split]
    frames = 0
    for scenario in scenarios:
        for name in scenario["scans"]:
            table = pq.read_table(os.path.join(directory, name), columns=["ranges", "class_id"])
            frames += table.num_rows
            ranges = pc.list_flatten(table["ranges"])
            class_ids = pc.list_flatten(table["class_id"])
            for key, values in (
                ("beams", class_ids),
                ("returns", pc.filter(class_ids, pc.is_finite(ranges))),
            ):
                for entry in pc.value_counts(values).to_pylist():
                    stats[key][classes[entry["values"]]] += entry["counts"]
        for name in scenario["objects"]:
            table = pq.read_table(os.path.join(directory, name), columns=["class", "moving"])
            grouped = table.group_by("class").aggregate([("moving", "count"), ("moving", "sum")])
            for row in grouped.to_pylist():
                stats["object_rows"][row["class"]] += row["moving_count"]
                stats["moving_object_rows"][row["class"]] += row["moving_sum"] or 0
    return {"scenarios": len(scenarios), "frames": frames, "stats": stats, "classes": classes}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directory")
    parser.add_argument("--split", choices=["train", "val", "test"])
    parser.add_argument("--json", action="store_true", help="print the statistics as JSON")
    args = parser.parse_args()
    result = class_statistics(args.directory, args.split)
    if args.json:
        json.dump(result, sys.stdout, indent=1, sort_keys=True)
        print()
        return
    stats = result["stats"]
    print(f"{result['scenarios']} scenarios, {result['frames']} frames")
    print(f"{'id':>2} {'class':<12} {'beams':>10} {'returns':>10} {'objects':>9} {'moving':>9} {'fraction':>8}")
    for class_id, name in sorted(result["classes"].items()):
        rows = stats["object_rows"][name]
        moving = stats["moving_object_rows"][name]
        fraction = f"{moving / rows:.4f}" if rows else "-"
        print(
            f"{class_id:>2} {name:<12} {stats['beams'][name]:>10} {stats['returns'][name]:>10} "
            f"{rows:>9} {moving:>9} {fraction:>8}"
        )


if __name__ == "__main__":
    main()
