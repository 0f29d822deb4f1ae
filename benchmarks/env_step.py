"""Environment steps per second on one core, SB3 not involved.

    python benchmarks/env_step.py [--steps N] [--repeats R] [--preset realistic-hifi]
    python benchmarks/env_step.py --preset realistic-hifi --before-after [--repeats R] [--cpu-time]

Plays whole test days with a fixed sequence of random actions and reports the median rate
over repeats, for the raw environments and for ``gymnasium.make`` (which adds Gymnasium's
order-enforcing and passive-checker wrappers). Goal (issue 2): >= 20,000 lower steps/s; on the
PyWake plant (``--preset realistic-hifi``, issue 11): >= 5,000. The ``cold`` case empties the
engine's memo of farm blocks at every reset (a day the plant has not simulated yet). The
``new inductions every f`` case is the battery environment under an upper level that commands
new random inductions at every decision, as a learning upper agent does in the bi-level
trainer; joint and upper environments command new random inductions at every step.

``--before-after`` (an engine with a memo, PyWake): every case on three plants in turn within
each repeat, interleaved in one process so that a loaded machine slows all three alike: the
Jensen plant of the same config (``plant.engine: jensen``), the PyWake plant as it was before
issue 11's speed work (PyWake's public call, every block the 240-minute lookahead) and as it
is (the direct propagation call, first blocks of ``f`` minutes). Each measurement starts on an
empty memo. Prints medians and the ratios of medians.

``--cpu-time`` times the process's CPU instead of the wall clock: on cores shared with other
work, a step's wall time also holds the time spent waiting for a core.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

import sb3_wsis  # noqa: F401
from sb3_wsis.controllers.base import BaseController, EpisodeContext, Level
from sb3_wsis.envs import WSISJointEnv, WSISLowerEnv, WSISUpperEnv
from sb3_wsis.system.config import WSISConfig, load_config


class RandomUpper(BaseController):
    """New random inductions at every decision (a learning upper agent's pattern)."""

    level: Level = "upper"
    name: str = "random"

    def __init__(self, seed: int = 0) -> None:
        super().__init__()
        self.rng = np.random.default_rng(seed)

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        self.n = context.config.n_turbines

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        return self.rng.uniform(-1, 1, self.n).astype(np.float32)


def farm_of(env: gym.Env) -> object:
    return env.unwrapped.plant.farm  # type: ignore[attr-defined]


def forget(env: gym.Env) -> None:
    """Empty the plant engine's memo of farm blocks (PyWake), as on a day never seen before."""
    memo = getattr(farm_of(env), "memo", None)
    if memo is not None:
        memo.clear()


def set_engine(env: gym.Env, before: bool) -> None:
    """The PyWake plant as before issue 11's speed work (``before``) or as it is."""
    farm = farm_of(env)
    memo = getattr(farm, "memo", None)
    if memo is None:
        return
    import py_wake

    from sb3_wsis.physics.engines.pywake import PYWAKE_VERSION

    memo.adaptive = not before
    farm.direct = not before and py_wake.__version__ == PYWAKE_VERSION  # type: ignore[attr-defined]


def clock_of(args: argparse.Namespace) -> Callable[[], float]:
    """The clock of the measurements: the process's CPU time with ``--cpu-time``, else the wall's."""
    return time.process_time if args.cpu_time else time.perf_counter


def rate(
    env: gym.Env,
    steps: int,
    seed: int = 0,
    cold: bool = False,
    clock: Callable[[], float] = time.perf_counter,
) -> float:
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, size=(steps, *env.action_space.shape)).astype(np.float32)
    forget(env)  # every measurement starts on an empty memo
    env.reset(seed=seed)
    t0 = clock()
    for k in range(steps):
        _, _, terminated, truncated, _ = env.step(actions[k])
        if terminated or truncated:
            if cold:
                forget(env)
            env.reset()
    return steps / (clock() - t0)


def cases(config: WSISConfig) -> dict[str, Callable[[], gym.Env]]:
    return {
        "lower (raw)": lambda: WSISLowerEnv(config, days="test"),
        # Every episode on an empty memo: the first visit of a day (PyWake's cost; Jensen has none).
        "lower (raw, cold)": lambda: WSISLowerEnv(config, days="test"),
        "lower, new inductions every f": lambda: WSISLowerEnv(config, days="test", upper=RandomUpper()),
        "lower (gym.make)": lambda: gym.make("sb3_wsis/WSISLower-v0", config=config, days="test"),
        "joint (raw)": lambda: WSISJointEnv(config, days="test"),
        "upper (raw)": lambda: WSISUpperEnv(config, days="test"),
    }


def steps_of(name: str, steps: int) -> int:
    return steps if name.startswith("lower") else steps // 5


def plain(args: argparse.Namespace) -> None:
    config = load_config(args.preset)
    for name, make in cases(config).items():
        env = make()
        steps = steps_of(name, args.steps)
        rates = [rate(env, steps, seed, "cold" in name, clock_of(args)) for seed in range(args.repeats)]
        per_minute = " (x5 minutes per step)" if not name.startswith("lower") else ""
        print(f"{name:30s} {statistics.median(rates):10,.0f} steps/s{per_minute}  (min {min(rates):,.0f})")


def before_after(args: argparse.Namespace) -> None:
    hifi = load_config(args.preset)
    if hifi.plant.engine == "jensen":
        raise SystemExit(f"--before-after compares engines with a memo; preset {args.preset} runs on Jensen")
    jensen = hifi.replace(**{"plant.engine": "jensen"})
    print(
        "case | Jensen | PyWake before | PyWake after | after / before | Jensen / after  (steps/s, medians)"
    )
    for name, make in cases(hifi).items():
        envs = {"jensen": cases(jensen)[name](), "before": make(), "after": make()}
        steps = steps_of(name, args.steps)
        rates: dict[str, list[float]] = {k: [] for k in envs}
        for seed in range(args.repeats):
            for mode, env in envs.items():
                set_engine(env, before=mode == "before")  # the two PyWake envs share one farm
                rates[mode].append(rate(env, steps, seed, "cold" in name, clock_of(args)))
        med = {k: statistics.median(v) for k, v in rates.items()}
        print(
            f"{name} | {med['jensen']:,.0f} | {med['before']:,.0f} | {med['after']:,.0f} | "
            f"{med['after'] / med['before']:.2f} | {med['jensen'] / med['after']:.1f}",
            flush=True,
        )
        set_engine(envs["after"], before=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--steps", type=int, default=20_000, help="lower steps per run (a fifth for joint/upper)"
    )
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--preset", default="realistic")
    parser.add_argument(
        "--before-after", action="store_true", help="Jensen, PyWake before and after, interleaved"
    )
    parser.add_argument("--cpu-time", action="store_true", help="steps per second of the process's CPU time")
    args = parser.parse_args()
    timing = "process CPU time" if args.cpu_time else "wall clock"
    print(f"python {platform.python_version()}, numpy {np.__version__}, preset {args.preset}, {timing}")
    if args.before_after:
        before_after(args)
    else:
        plain(args)


if __name__ == "__main__":
    main()
