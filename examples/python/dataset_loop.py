"""A training-data loop over simulated scans, in the shape of an ``IterableDataset``.

``ScanDataset`` needs only numpy. Each iteration simulates its scenarios afresh (same
seeds, same samples, bit for bit) and pays one call into the simulator per batch of
``batch`` scans (``Simulator.batch``), with the GIL released while it simulates.

To use it with PyTorch, derive from ``torch.utils.data.IterableDataset`` instead of
``object`` and hand it to a ``DataLoader`` with ``batch_size=None`` (the dataset already
yields batches)::

    class TorchScans(ScanDataset, torch.utils.data.IterableDataset):
        pass

    loader = torch.utils.data.DataLoader(TorchScans(seeds=range(100)), batch_size=None,
                                         num_workers=2)
    for x, y in loader:          # x: (B, 2, beams) float32, y: (B, beams) int64 tensors
        ...                      # (with batch_size=None, default_convert makes the tensors)

With ``num_workers > 1``, split ``seeds`` between workers with
``torch.utils.data.get_worker_info()`` in ``__iter__``.

Run: python examples/python/dataset_loop.py
"""

import argparse

import numpy as np

import urbanscan


class ScanDataset:
    """Yields ``(x, y)`` batches: ``x`` the ranges (B × beams, float32, no return = 0 and
    a mask channel), ``y`` the per-beam label: 1 where the beam hit a moving object."""

    def __init__(self, seeds, blocks=(2, 2), traffic="medium", duration=10.0, batch=256, max_range=80.0):
        self.seeds = list(seeds)
        self.blocks = blocks
        self.traffic = traffic
        self.duration = duration
        self.batch = batch
        self.max_range = max_range

    def __iter__(self):
        for seed in self.seeds:
            scenario = urbanscan.Scenario.generate(seed, blocks=self.blocks, traffic=self.traffic)
            sim = urbanscan.Simulator(scenario, duration=self.duration)
            while (b := sim.batch(self.batch)) is not None:
                ranges = b["ranges"]
                valid = np.isfinite(ranges)
                x = np.stack([np.where(valid, ranges, 0.0) / self.max_range, valid], axis=1)
                y = b["moving"].astype(np.int64)
                yield x.astype(np.float32), y


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--out", help="unused (the tests pass it to every example)")
    args = parser.parse_args()
    data = ScanDataset(seeds=range(args.seeds), duration=args.duration)
    scans = moving = 0
    for x, y in data:
        scans += x.shape[0]
        moving += int(y.sum())
    print(f"{scans} scans, {moving} beams on moving objects; x {x.shape} {x.dtype}, y {y.shape} {y.dtype}")


if __name__ == "__main__":
    main()
