"""Our Jensen farm against PyWake over random farms: the table of docs/physics.md.

    pip install py_wake   # or: pip install -e .[validate]
    python scripts/validate_wake.py

The same random farms as ``tests/test_validate_peers.py`` (seed 2026, 20 per case); prints, per
combination and overlap, the turbines, how many are waked, and the largest speed difference.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_validate_peers import DISK, pywake_speeds, random_farm

from sb3_wsis.physics import Farm


def main() -> None:
    print("| combination | overlap | turbines | waked | largest \\|U_ours - U_PyWake\\| (m/s) |")
    print("|---|---|---|---|---|")
    for combination in ("rss", "linear", "max"):
        for overlap in ("hub", "area"):
            rng = np.random.default_rng(2026)
            worst, waked, total = 0.0, 0, 0
            for _ in range(20):
                x, y, direction = random_farm(rng)
                alpha = rng.uniform(0.02, 0.45, len(x))
                speed = float(rng.uniform(4, 20))
                farm = Farm.build(x, y, DISK, combination=combination, overlap=overlap)  # type: ignore[arg-type]
                ours = farm.evaluate([speed], direction, alpha).speed[0]
                theirs = pywake_speeds(x, y, alpha, speed, direction, combination, overlap)
                worst = max(worst, float(np.abs(ours - theirs).max()))
                waked += int(np.count_nonzero(ours < speed - 1e-9))
                total += len(x)
            print(f"| {combination} | {overlap} | {total} | {waked} | {worst:.1e} |")


if __name__ == "__main__":
    main()
