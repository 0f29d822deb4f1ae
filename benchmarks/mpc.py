"""Time of one MPC decision and of the whole-day oracle, on one core.

    python benchmarks/mpc.py [--preset realistic] [--day moderate-2] [--horizon 60]
                             [--decisions 300] [--repeats 5]

- MPC decision: building (forecast, right-hand sides, bounds) plus solving the horizon's LP with
  HiGHS, timed by :meth:`MPCLower.plan` on the observations of a real day played with the MPC
  itself; the median over ``--decisions`` minutes. Goal (issue 5): <= 5 ms at H = 60.
- Oracle day: :meth:`OracleLower.reset` (the farm power of the day under the wake-aware upper
  level, then one LP over 1440 minutes); the median over ``--repeats``. Goal: <= 0.5 s.
- Also: the exact-violation MILP oracle (``oracle-vo``) and the whole played MPC day.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
import scipy

from sb3_wsis.controllers.base import EpisodeContext
from sb3_wsis.controllers.mpc import MPCLower
from sb3_wsis.controllers.oracle import OracleLower
from sb3_wsis.controllers.registry import VO_WEIGHT, make_team
from sb3_wsis.controllers.wake_steering import WakeSteeringUpper
from sb3_wsis.envs.days import DaySource
from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.evaluation.runner import play_day
from sb3_wsis.system.config import preset


def mpc_decisions(config_name: str, day_name: str, horizon: int, decisions: int) -> list[float]:
    """Seconds of :meth:`MPCLower.plan` on the first ``decisions`` minutes of a played day."""
    config = preset(config_name)
    env = WSISLowerEnv(config, days=[DaySource(config, "test").get(day_name)], upper=WakeSteeringUpper())
    obs, _ = env.reset(options={"day": 0})
    assert env.context is not None
    mpc = MPCLower(horizon=horizon)
    mpc.reset(env.context)
    seconds = []
    for _ in range(min(decisions, config.episode.minutes)):
        t0 = time.perf_counter()
        mpc.plan(obs)
        seconds.append(time.perf_counter() - t0)
        obs, _, _, truncated, _ = env.step(mpc.act(obs))
        if truncated:
            break
    return seconds


def oracle_day(config_name: str, day_name: str, vo_weight: float) -> float:
    """Seconds of one :meth:`OracleLower.reset` on a whole day."""
    config = preset(config_name)
    env = WSISLowerEnv(config, days=[DaySource(config, "test").get(day_name)], upper=WakeSteeringUpper())
    env.reset(options={"day": 0})
    assert env.context is not None
    context = EpisodeContext(config=config, series=env.context.series, day=day_name)
    oracle = OracleLower(vo_weight=vo_weight)
    t0 = time.perf_counter()
    oracle.reset(context)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--preset", default="realistic")
    parser.add_argument("--day", default="moderate-2")
    parser.add_argument("--horizon", type=int, default=60)
    parser.add_argument("--decisions", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--full-day", action="store_true", help="also play a whole MPC day")
    args = parser.parse_args()
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        f"preset {args.preset}, day {args.day}"
    )
    oracle_day(args.preset, args.day, 0.0)  # warm the wake-steering cache and imports
    ms = np.asarray(mpc_decisions(args.preset, args.day, args.horizon, args.decisions)) * 1e3
    print(
        f"MPC decision (H={args.horizon}, build + solve): median {np.median(ms):.2f} ms, "
        f"p90 {np.percentile(ms, 90):.2f} ms, max {ms.max():.2f} ms over {ms.size} minutes  (goal <= 5 ms)"
    )
    for label, weight, goal in (
        ("oracle day (LP)", 0.0, "  (goal <= 0.5 s)"),
        ("oracle-vo day (MILP)", VO_WEIGHT, ""),
    ):
        seconds = [oracle_day(args.preset, args.day, weight) for _ in range(args.repeats)]
        print(f"{label:22s}: median {statistics.median(seconds):.3f} s, max {max(seconds):.3f} s{goal}")
    if args.full_day:
        config = preset(args.preset)
        t0 = time.perf_counter()
        play_day(
            config, DaySource(config, "test").get(args.day), make_team("mpc", config, horizon=args.horizon)
        )
        print(f"MPC whole day played: {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
