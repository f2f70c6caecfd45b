"""Python against Rust, in one run of one build: scans/s of `Simulator.batch(256)` and
frames/s of `Detector.process` from Python, beside `urbanscan bench`'s own measurements
(`urbanscan::bench::bench`, called inside the same extension module: same code, same
compiler profile, same machine load), on the benchmark's reference city (361 beams).

Rounds alternate Rust and Python so that both see the same load; the best round of each
is compared (and every round printed). Build the package optimised first:

    maturin develop --profile pyext -m python/Cargo.toml
    python benches/python_bench.py [--scans 2000] [--rounds 3] [--json]
"""

import argparse
import json
import time

import numpy as np

import urbanscan


def python_sim(scans):
    sim = urbanscan.Simulator(urbanscan.Scenario.reference(1))
    n = 0
    t = time.perf_counter()
    while n < scans:
        b = sim.batch(min(256, scans - n))
        if b is None:
            break
        n += b["ranges"].shape[0]
    return n / (time.perf_counter() - t)


def python_detector(scans):
    sim = urbanscan.Simulator(urbanscan.Scenario.reference(1))
    b = sim.batch(scans)
    angles = sim.angles
    angle_min, inc = float(angles[0]), float(angles[1] - angles[0])
    ranges = [np.ascontiguousarray(r) for r in b["ranges"]]
    stamps = [float(s) for s in b["stamp"]]
    det = urbanscan.Detector()
    t = time.perf_counter()
    for r, s in zip(ranges, stamps):
        det.process(r, angle_min, inc, s)
    return len(ranges) / (time.perf_counter() - t)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scans", type=int, default=2000)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
    rounds = []
    for _ in range(a.rounds):
        rust = urbanscan._bench(a.scans)
        rounds.append(
            {
                "rust_sim_scans_per_s": rust["sim_scans_per_s"],
                "python_batch256_scans_per_s": python_sim(a.scans),
                "rust_detector_frames_per_s": rust["detector_frames_per_s"],
                "python_detector_frames_per_s": python_detector(a.scans),
            }
        )
        if not a.json:
            print("  ".join(f"{k} {v:,.0f}" for k, v in rounds[-1].items()), flush=True)
    best = {k: max(r[k] for r in rounds) for k in rounds[0]}
    best["sim_ratio"] = best["python_batch256_scans_per_s"] / best["rust_sim_scans_per_s"]
    best["detector_ratio"] = best["python_detector_frames_per_s"] / best["rust_detector_frames_per_s"]
    if a.json:
        print(json.dumps({"rounds": rounds, "best": best}, indent=2))
    else:
        print(
            f"best: simulator Python {best['python_batch256_scans_per_s']:,.0f} / Rust "
            f"{best['rust_sim_scans_per_s']:,.0f} scans/s = {best['sim_ratio']:.0%}; detector Python "
            f"{best['python_detector_frames_per_s']:,.0f} / Rust {best['rust_detector_frames_per_s']:,.0f} "
            f"frames/s = {best['detector_ratio']:.0%}"
        )


if __name__ == "__main__":
    main()
