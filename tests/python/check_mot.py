"""CLEAR MOT of a run computed by the `motmetrics` package, the independent reference
for urbanscan's `src/mot.rs`.

Usage: python check_mot.py FRAMES.jsonl

FRAMES.jsonl holds one JSON object per frame: `objects` (ground-truth ids), `hypotheses`
(track ids) and `distances` (objects x hypotheses, metres, `null` where gated out). Each
frame goes to `motmetrics.MOTAccumulator.update(oids, hids, dists)` with NaN for `null`.
Prints one JSON object with motmetrics' figures.
"""

import json
import sys

import motmetrics as mm
import numpy as np

METRICS = [
    "num_frames",
    "num_objects",
    "num_predictions",
    "num_matches",
    "num_switches",
    "num_misses",
    "num_false_positives",
    "num_fragmentations",
    "mota",
    "motp",
]


def main() -> None:
    acc = mm.MOTAccumulator(auto_id=True)
    with open(sys.argv[1], encoding="utf-8") as f:
        for line in f:
            frame = json.loads(line)
            oids = frame["objects"]
            hids = frame["hypotheses"]
            dists = np.full((len(oids), len(hids)), np.nan)
            for i, row in enumerate(frame["distances"]):
                for j, d in enumerate(row):
                    if d is not None:
                        dists[i, j] = d
            acc.update(oids, hids, dists)
    summary = mm.metrics.create().compute(acc, metrics=METRICS, name="run")
    out = {}
    for name in METRICS:
        v = summary[name].iloc[0]
        v = v.item() if hasattr(v, "item") else v
        out[name] = None if isinstance(v, float) and np.isnan(v) else v
    json.dump(out, sys.stdout, sort_keys=True)


if __name__ == "__main__":
    main()
