"""simulate_half_joint through the Python interface, issue 15 item 3 (docs/BENCHMARKS.md).

1M steps of 1/24 s at strength 60 N m, once with a constant 30 N m and once alternating
30 / 2 N m every 100 s (the window length jumps); ``time.process_time`` around each call,
7 calls, min and median. Run with the build's module on the path:

    HALFJOINT_BUILD=build /usr/bin/python3 benchmarks/simulate_benchmark.py
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

BUILD = Path(os.environ.get("HALFJOINT_BUILD", "build"))
sys.path.insert(0, str(BUILD / "python"))

import halfjoint  # noqa: E402

STEPS = 1_000_000
DT = 1.0 / 24.0
CALLS = 7


def main() -> None:
    t = np.arange(STEPS) * DT
    loads = {
        "constant": np.full(STEPS, 30.0),
        "alternating": np.where((t // 100.0) % 2 == 0, 30.0, 2.0),
    }
    for name, torque in loads.items():
        times = []
        for _ in range(CALLS):
            start = time.process_time()
            halfjoint.simulate_half_joint(torque, 60.0, DT)
            times.append(time.process_time() - start)
        print(
            f"{name}: min {1e3 * min(times):.1f} ms, median {1e3 * statistics.median(times):.1f} ms"
        )


if __name__ == "__main__":
    main()
