"""IR-SIM's Lidar2D on a street comparable to urbanscan's default street, for the side by
side of BENCHMARKS.md: scans/s of ``env.step()`` (kinematics, collisions and the 2D
lidar's ray casting, no display) with a 361-beam, 180°, 80 m lidar on a robot driving at
8.3 m/s down a 400 m street between 40 rectangular buildings and 8 parked cars, with 12
moving obstacles, stepped at 37.5 Hz.

IR-SIM is not a dependency of urbanscan: run it in a throwaway venv,

    python3 -m venv /tmp/irsim && /tmp/irsim/bin/pip install ir-sim==2.12.0
    /tmp/irsim/bin/python benches/irsim_compare.py [--scans 1000]
"""

import argparse
import os
import tempfile
import time

import irsim


def world_yaml():
    buildings = []
    for i in range(20):
        x = 10 + i * 19.5
        buildings.append((x, 14.0))
        buildings.append((x, -14.0))
    parked = [(30 + 40 * i, -4.5) for i in range(8)]
    movers = [(20 + 30 * i, 1.75 if i % 2 else -1.75) for i in range(12)]
    lines = [
        "world:",
        "  height: 60",
        "  width: 420",
        "  offset: [-10, -30]",
        f"  step_time: {1 / 37.5}",
        "  sample_time: 1000",
        "  collision_mode: unobstructed",
        "robot:",
        "  - kinematics: {name: 'diff'}",
        "    shape: {name: 'rectangle', length: 4.5, width: 1.8}",
        "    state: [0, -1.75, 0]",
        "    goal: [400, -1.75, 0]",
        "    vel_max: [8.3, 1]",
        "    behavior: {name: 'dash'}",
        "    sensors:",
        "      - name: 'lidar2d'",
        "        range_min: 0.1",
        "        range_max: 80",
        "        angle_range: 3.14159265",
        "        number: 361",
        "        noise: True",
        "        std: 0.01",
        "obstacle:",
        f"  - number: {len(buildings)}",
        "    distribution: {name: 'manual'}",
        "    shape: {name: 'rectangle', length: 17, width: 10}",
        "    state: [" + ", ".join(f"[{x}, {y}, 0]" for x, y in buildings) + "]",
        f"  - number: {len(parked)}",
        "    distribution: {name: 'manual'}",
        "    shape: {name: 'rectangle', length: 4.5, width: 1.8}",
        "    state: [" + ", ".join(f"[{x}, {y}, 0]" for x, y in parked) + "]",
        f"  - number: {len(movers)}",
        "    distribution: {name: 'manual'}",
        "    kinematics: {name: 'omni'}",
        "    shape: {name: 'circle', radius: 0.9}",
        "    behavior: {name: 'dash'}",
        "    vel_max: [10, 10]",
        "    state: [" + ", ".join(f"[{x}, {y}, 0]" for x, y in movers) + "]",
        "    goal: [" + ", ".join(f"[{400 - x}, {y}, 0]" for x, y in movers) + "]",
    ]
    return "\n".join(lines) + "\n"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scans", type=int, default=1000)
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "street.yaml")
        with open(path, "w") as f:
            f.write(world_yaml())
        env = irsim.make(path, display=False, log_level="ERROR")
        env.step()
        t = time.perf_counter()
        returns = 0
        for _ in range(a.scans):
            env.step()
            scan = env.get_lidar_scan()
            returns += sum(1 for r in scan["ranges"] if r < 80)
        dt = time.perf_counter() - t
        print(f"IR-SIM {irsim.version.__version__ if hasattr(irsim, 'version') else ''} Lidar2D, 361 beams: "
              f"{a.scans / dt:,.0f} scans/s ({a.scans} env.step() in {dt:.2f} s, "
              f"{returns / a.scans:.0f} returns per scan)")


if __name__ == "__main__":
    main()
