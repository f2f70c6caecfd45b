"""Plots one simulated scan in the sensor frame, coloured by ground-truth class, with
matplotlib if it is installed (``pip install matplotlib``); without it, prints the scan's
summary and exits 0.

Run: python examples/python/plot_scan.py [--frame 100] [--out scan.png]
"""

import argparse

import numpy as np

import urbanscan


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frame", type=int, default=100, help="scan number in the default street")
    parser.add_argument("--out", default="scan.png", help="image file to write")
    args = parser.parse_args()

    sim = urbanscan.Simulator(urbanscan.Scenario.default())
    sim.take(args.frame)
    (frame,) = sim.take(1)
    hit = np.isfinite(frame.ranges)
    x = frame.ranges[hit] * np.cos(frame.angles[hit])
    y = frame.ranges[hit] * np.sin(frame.angles[hit])
    classes = frame.class_id[hit]
    print(f"frame {frame.frame} at {frame.stamp:.2f} s: {hit.sum()} returns of {hit.size} beams, "
          f"{int(frame.moving.sum())} on moving objects")
    try:
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot")
        return
    fig, ax = plt.subplots(figsize=(7, 5))
    for cid in np.unique(classes):
        sel = classes == cid
        ax.scatter(x[sel], y[sel], s=4, label=urbanscan.CLASSES[cid])
    ax.plot([0], [0], "k^", label="sensor")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, forward)")
    ax.set_ylabel("y (m, left)")
    ax.legend(loc="upper right", fontsize="small")
    ax.set_title(f"default street, scan {frame.frame}")
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
