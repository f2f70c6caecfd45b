"""Summarises a rerun recording with rerun's own reader (rerun-sdk's RrdReader).

Usage: python read_rrd.py FILE.rrd

Prints one JSON object: for every entity path, the rows logged on timelines ("rows"),
the static rows ("static_rows"), the distinct values of the `scan` timeline ("scans"),
and per component the total number of instances over all rows ("instances"), plus for
`*:labels` components the count of each label value ("labels") and for `*:class_ids`
the count of each class id ("class_ids"), and per value of the `scan` timeline the
instances of each component in the rows of that scan ("per_scan": scan -> component -> n).
"""

import json
import sys
from collections import Counter, defaultdict

from rerun.experimental import RrdReader


def main() -> None:
    path = sys.argv[1]
    entities = defaultdict(
        lambda: {
            "rows": 0,
            "static_rows": 0,
            "scans": set(),
            "instances": Counter(),
            "labels": Counter(),
            "class_ids": Counter(),
            "per_scan": defaultdict(Counter),
        }
    )
    for chunk in RrdReader(path).stream():
        e = entities[chunk.entity_path]
        if chunk.is_static:
            e["static_rows"] += chunk.num_rows
        else:
            e["rows"] += chunk.num_rows
        batch = chunk.to_record_batch()
        scans = batch.column("scan").to_pylist() if "scan" in batch.schema.names else None
        for name in batch.schema.names:
            if name == "scan":
                e["scans"].update(v for v in batch.column(name).to_pylist() if v is not None)
                continue
            if ":" not in name or name.startswith("rerun."):
                continue
            values = batch.column(name).to_pylist()
            for k, row in enumerate(values):
                if row is None:
                    continue
                items = row if isinstance(row, list) else [row]
                e["instances"][name] += len(items)
                if scans is not None and scans[k] is not None:
                    e["per_scan"][str(scans[k])][name] += len(items)
                if name.endswith(":labels"):
                    e["labels"].update(str(v) for v in items)
                elif name.endswith(":class_ids"):
                    e["class_ids"].update(str(v) for v in items)
    out = {
        path: {
            "rows": e["rows"],
            "static_rows": e["static_rows"],
            "scans": len(e["scans"]),
            "instances": dict(e["instances"]),
            "labels": dict(e["labels"]),
            "class_ids": dict(e["class_ids"]),
            "per_scan": {scan: dict(c) for scan, c in e["per_scan"].items()},
        }
        for path, e in entities.items()
    }
    json.dump(out, sys.stdout, indent=1, sort_keys=True)


if __name__ == "__main__":
    main()
