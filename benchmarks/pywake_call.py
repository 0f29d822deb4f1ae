"""What one PyWake evaluation of the plant costs, and where the time goes (issue 11).

    python benchmarks/pywake_call.py [--repeats R] [--preset realistic-hifi] [--wall]
    python benchmarks/pywake_call.py --profile [--calls N]

Times :meth:`~sb3_wsis.physics.engines.pywake.PyWakeFarm.evaluate` for blocks of 6 (a new
induction vector's first block), 60, 240 and 1,440 minutes at new random inductions in three
ways: PyWake's own code (its public call and its grid interpolator; ``direct`` off: the plant
before issue 11's speed work), the direct propagation call alone (PyWake's interpolator kept),
and both shortcuts (``direct`` on: the plant now). Interleaved in one process: each repeat
times every case once, in turn, so a loaded machine slows all alike. Prints median
milliseconds of the process's CPU time (``--wall``: of the wall clock, which on cores shared
with other work also holds the waits for a core, as long as a short call) and ratios of
medians. ``--profile`` runs cProfile over ``--calls`` evaluations of 6 minutes (``--path``:
``both`` shortcuts, default, or ``own``: PyWake's own code) and prints the share of their time
in PyWake's parts.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import platform
import pstats
import statistics
import time
from collections.abc import Callable

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

from sb3_wsis.physics.engines.pywake import PyWakeFarm
from sb3_wsis.system.config import load_config
from sb3_wsis.system.plant import build_farm

BLOCKS = (6, 60, 240, 1440)  # 6: a new vector's first block (f + 1)

#: Parts of a call in the profile: (label, file suffix, function name); cumulative times.
PARTS = (
    ("PyWake's propagation (everything below)", "engineering_models.py", "_propagate_deficit"),
    ("  wake deficit with its Gaussian-overlap rotor average", "deficit_model.py", "__call__"),
    ("    of which the overlap table's interpolation (PyWake's)", "grid_interpolator.py", "__call__"),
    ("    of which the overlap table's interpolation (RegularBilinear)", "pywake.py", "__call__"),
    ("  added turbulence with its area-overlap rotor average", "turbulence_model.py", "__call__"),
    ("  our turbine's power and thrust (PyWake calls them)", "pywake.py", "power_ct"),
    ("  down- and cross-wind distances", "distance.py", "__call__"),
)


def inputs(rng: np.random.Generator, n: int, minutes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A block of the realistic test days' kind: speeds 4-20 m/s, directions near the row."""
    return rng.uniform(4, 20, minutes), rng.uniform(195, 215, minutes), rng.uniform(0.1, 0.33, n)


PATHS = ("own", "direct call", "both")


def set_path(farm: PyWakeFarm, path: str, pinned: bool) -> None:
    """PyWake's own code, the direct call with PyWake's interpolator, or both shortcuts."""
    farm.direct = path != "own" and pinned
    overlap = farm._overlap  # the Gaussian overlap the shortcuts switch
    if overlap is not None:
        overlap.lean = path == "both" and pinned


def timings(farm: PyWakeFarm, repeats: int, clock: Callable[[], float]) -> None:
    rng = np.random.default_rng(0)
    pinned = farm.direct
    times: dict[tuple[str, int], list[float]] = {}
    for _ in range(3):  # the first call loads PyWake's overlap table: not a call's cost
        farm.evaluate(*inputs(rng, farm.n, 5))
    for _ in range(repeats):
        for minutes in BLOCKS:
            for path in PATHS:
                set_path(farm, path, pinned)
                args = inputs(rng, farm.n, minutes)
                t0 = clock()
                farm.evaluate(*args)
                times.setdefault((path, minutes), []).append(clock() - t0)
    farm.direct = pinned
    med = {k: statistics.median(v) for k, v in times.items()}
    old = med[("own", 240)]  # a new vector's block before: 240 minutes on PyWake's own code
    print("minutes | own ms | direct call ms | both ms | both / own | own / own 240 | both / own 240")
    for minutes in BLOCKS:
        own, call, both = (med[(path, minutes)] for path in PATHS)
        ms = f"{1e3 * own:.2f} | {1e3 * call:.2f} | {1e3 * both:.2f}"
        print(f"{minutes} | {ms} | {both / own:.2f} | {own / old:.2f} | {both / old:.2f}")


def profile(farm: PyWakeFarm, calls: int, path: str) -> None:
    set_path(farm, path, farm.direct)
    rng = np.random.default_rng(1)
    for _ in range(3):  # the first call loads PyWake's overlap table: not a call's cost
        farm.evaluate(*inputs(rng, farm.n, 5))
    blocks = [inputs(rng, farm.n, 6) for _ in range(calls)]
    profiler = cProfile.Profile(time.process_time)  # CPU time: the machine may be busy
    profiler.enable()
    for block in blocks:
        farm.evaluate(*block)
    profiler.disable()
    stats = pstats.Stats(profiler).stats  # type: ignore[attr-defined]
    total = sum(tt for (_, _, name), (_, _, tt, _, _) in stats.items())
    print(
        f"{calls} evaluations of 6 minutes ({path}), {1e3 * total / calls:.2f} ms of CPU each under cProfile"
    )
    for label, suffix, function in PARTS:
        cumulative = sum(
            ct
            for (file, _, name), (_, _, _, ct, _) in stats.items()
            if file.endswith(suffix) and name == function
        )
        print(f"{label:66s} {100 * cumulative / total:5.1f} %")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="realistic-hifi")
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--calls", type=int, default=300)
    parser.add_argument("--path", choices=PATHS, default="both", help="the code path --profile runs")
    parser.add_argument("--wall", action="store_true", help="time the wall clock, not the process's CPU")
    args = parser.parse_args()
    farm = build_farm(load_config(args.preset))
    if not isinstance(farm, PyWakeFarm):
        raise SystemExit(f"preset {args.preset} does not run on PyWake (plant.engine)")
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, preset {args.preset}, {farm.n} turbines"
    )
    if args.profile:
        profile(farm, args.calls, args.path)
    else:
        timings(farm, args.repeats, time.perf_counter if args.wall else time.process_time)


if __name__ == "__main__":
    main()
