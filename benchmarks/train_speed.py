"""Training speed: PAMA-DDPG's bi-level trainer versus stock SB3 ``DDPG.learn()``.

    python benchmarks/train_speed.py [--steps N] [--repeats R] [--threads T] [--adam MODE]
    python benchmarks/train_speed.py --before-after     # default settings vs the tuned ones
    python benchmarks/train_speed.py --engines --preset realistic-hifi   # Jensen vs PyWake plant

Both train on the lower environment (``sb3_wsis/WSISLower-v0``, one step = one minute) with
the same networks (default the seed's 400-300-400, ReLU) and batch size (32). ``--warmup``
untimed steps come first (learning starts after 200): they fill the replay buffers and bring
Adam's state to what a long training runs on (dead ReLU units' moments decay below float32's
normal range after about 800 updates, ``sb3_wsis/policies/numerics.py``), so every timed step
does one gradient update of the battery agent in the steady state of a real training; PAMA-DDPG
also updates its upper agent after each of its decisions (every ``f = 5`` minutes: 1/f more
updates) and adds the PINN term. Reported: environment (lower) steps per second of stock DDPG,
of stock DDPG run with subnormals flushed to zero (what PAMA-DDPG's updates do by default; a
stock user gets it with ``torch.set_flush_denormal(True)``) and of PAMA-DDPG, medians over
interleaved repeats, and the ratios. Goal (issue 10): PAMA-DDPG >= 1.5x stock DDPG per lower step.

``--threads`` sets ``torch.set_num_threads`` and ``--adam`` the Adam implementation
(``default``: torch's choice, the per-tensor loop on CPU; ``foreach``; ``fused``), for both.
``--hog N`` runs N busy-looping processes meanwhile, to measure on cores shared with other work
(a CI runner, a parallel test suite) reproducibly.

``--engines`` (a preset on an engine with a memo, PyWake): PAMA-DDPG only, on three plants in
turn within each repeat: the Jensen plant of the same config (``plant.engine: jensen``), the
PyWake plant as before issue 11's speed work and as it is (``benchmarks/env_step.py
--before-after`` says what changed). The upper agent commands new inductions at every
decision, so each of them is one PyWake evaluation. ``--cpu-time`` times the process's CPU
instead of the wall clock (on shared cores the wall clock also holds the waits for a core).
"""

from __future__ import annotations

import argparse
import multiprocessing
import platform
import statistics
import time
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import DDPG

import sb3_wsis
from sb3_wsis.envs.lower import WSISLowerEnv
from sb3_wsis.hierarchical import AgentSettings, BilevelTrainer
from sb3_wsis.hierarchical.noise import GaussianNoise
from sb3_wsis.policies.numerics import flush_denormals

#: Steps before learning starts (the replay buffer's first fill).
LEARNING_STARTS = 200


def optimizer_kwargs(adam: str) -> dict[str, bool]:
    return {} if adam == "default" else {adam: True}


def stock_rate(args: argparse.Namespace, seed: int, flush: bool = False) -> float:
    env = WSISLowerEnv(args.preset, days="train", config_overrides=overrides(args))
    model = DDPG(
        "MlpPolicy",
        env,
        learning_rate=1e-2,
        batch_size=args.batch,
        tau=1e-3,
        learning_starts=LEARNING_STARTS,
        buffer_size=100_000,
        action_noise=GaussianNoise(0.1, 1, seed),
        policy_kwargs={"net_arch": args.net, "optimizer_kwargs": optimizer_kwargs(args.adam)},
        seed=seed,
    )
    with flush_denormals(flush):
        model.learn(args.warmup)
        t0 = time.perf_counter()
        model.learn(args.steps, reset_num_timesteps=False)
        return args.steps / (time.perf_counter() - t0)


def pama_rate(args: argparse.Namespace, seed: int) -> float:
    kwargs = {
        "learning_rate": 1e-2,
        "actor_learning_rate": 1e-4,
        "batch_size": args.batch,
        "tau": 1e-3,
        "learning_starts": LEARNING_STARTS,
        "buffer_size": 100_000,
        "policy_kwargs": {"net_arch": args.net, "optimizer_kwargs": optimizer_kwargs(args.adam)},
    }
    upper = AgentSettings("CentralisedCriticPolicy", dict(kwargs), "normal", 0.1)
    lower = AgentSettings("CentralisedCriticPolicy", dict(kwargs, omega_f=0.1), "normal", 0.1)
    if args.pama_ieee:
        upper, lower = (a.with_kwargs(flush_denormals=False) for a in (upper, lower))
    settings = overrides(args)
    if getattr(args, "jensen", False):  # --engines: the same config on the Jensen plant
        settings["plant.engine"] = "jensen"
    trainer = BilevelTrainer(args.preset, upper, lower, config_overrides=settings, seed=seed)
    clock = time.process_time if getattr(args, "cpu_time", False) else time.perf_counter
    trainer.learn(args.warmup)
    t0 = clock()
    trainer.learn(args.warmup + args.steps)
    return args.steps / (clock() - t0)


def overrides(args: argparse.Namespace) -> dict[str, float | int | str]:
    return {"reward.scale": 0.01, "episode.minutes": args.minutes}


def engines(args: argparse.Namespace) -> None:
    """PAMA-DDPG's steps/s on the Jensen twin, PyWake before and PyWake after, interleaved,
    and the share of each PyWake run's CPU time spent evaluating the farm."""
    import py_wake

    from sb3_wsis.physics.engines.pywake import PYWAKE_VERSION
    from sb3_wsis.system.config import load_config
    from sb3_wsis.system.plant import build_farm

    if args.threads:
        th.set_num_threads(args.threads)
    config = load_config(args.preset).replace(**overrides(args))
    if config.plant.engine == "jensen":
        raise SystemExit(f"--engines compares engines with a memo; preset {args.preset} runs on Jensen")
    farm: Any = build_farm(config)  # the one farm (cached per config) every trainer below plays
    evaluate, spent = farm.evaluate, [0.0, 0]

    def timed(*a: Any) -> Any:  # the plant calls farm.evaluate: count its CPU time and calls
        t0 = time.process_time()
        try:
            return evaluate(*a)
        finally:
            spent[0] += time.process_time() - t0
            spent[1] += 1

    farm.evaluate = timed
    jensen = argparse.Namespace(**{**vars(args), "jensen": True})
    rates: dict[str, list[float]] = {"jensen": [], "before": [], "after": []}
    shares: dict[str, list[float]] = {"before": [], "after": []}
    for r in range(args.repeats):
        rates["jensen"].append(pama_rate(jensen, r))
        for mode in ("before", "after"):
            farm.memo.adaptive = mode == "after"
            farm.direct = mode == "after" and py_wake.__version__ == PYWAKE_VERSION
            # The same seed replays the same days and inductions: a memo kept from the run
            # before would answer every call.
            farm.memo.clear()
            spent[:] = [0.0, 0]
            t0 = time.process_time()
            rates[mode].append(pama_rate(args, r))
            shares[mode].append(spent[0] / (time.process_time() - t0))
            print(f"  {mode}: {spent[1]} PyWake evaluations, {1e3 * spent[0] / max(spent[1], 1):.2f} ms each")
        print("  repeat", r, {k: round(v[-1], 1) for k, v in rates.items()}, flush=True)
    med = {k: statistics.median(v) for k, v in rates.items()}
    share = {k: 100 * statistics.median(v) for k, v in shares.items()}
    print(
        f"PAMA-DDPG steps/s (medians): Jensen {med['jensen']:.1f}, PyWake before {med['before']:.1f}, "
        f"PyWake after {med['after']:.1f}; after / before {med['after'] / med['before']:.3f}, "
        f"Jensen / after {med['jensen'] / med['after']:.3f}; PyWake's share of a run's CPU time "
        f"(warm-up and timed steps): before {share['before']:.1f} %, after {share['after']:.1f} %"
    )


def measure(args: argparse.Namespace) -> tuple[float, float, float]:
    """Median steps/s of stock DDPG, stock DDPG with subnormals flushed, and PAMA-DDPG,
    interleaved so load changes hit all three."""
    if args.threads:
        th.set_num_threads(args.threads)
    stock, flushed, pama = [], [], []
    for r in range(args.repeats):
        stock.append(stock_rate(args, r))
        flushed.append(stock_rate(args, r, flush=True))
        pama.append(pama_rate(args, r))
    return statistics.median(stock), statistics.median(flushed), statistics.median(pama)


def _spin() -> None:
    while True:
        pass


def report(label: str, args: argparse.Namespace, stock: float, flushed: float, pama: float) -> None:
    print(
        f"{label:28s} threads={th.get_num_threads()} adam={args.adam:8s} "
        f"stock DDPG {stock:7.1f}   stock DDPG flushed {flushed:7.1f}   PAMA-DDPG {pama:7.1f} steps/s   "
        f"PAMA/stock {pama / stock:.2f}   PAMA/flushed stock {pama / flushed:.2f}",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=1000, help="timed lower steps per run")
    parser.add_argument(
        "--warmup",
        type=int,
        default=2000,
        help="untimed steps before the timed ones (learning starts at 200)",
    )
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    parser.add_argument("--adam", choices=("default", "foreach", "fused"), default="default")
    parser.add_argument("--net", type=lambda s: [int(x) for x in s.split(",")], default=[400, 300, 400])
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--minutes", type=int, default=1440, help="episode length")
    parser.add_argument("--preset", default="realistic")
    parser.add_argument(
        "--before-after", action="store_true", help="default settings, then threads=1 + fused Adam"
    )
    parser.add_argument(
        "--pama-ieee", action="store_true", help="PAMA-DDPG keeps IEEE subnormals (flush_denormals: false)"
    )
    parser.add_argument("--hog", type=int, default=0, help="busy processes running meanwhile (shared cores)")
    parser.add_argument(
        "--engines", action="store_true", help="PAMA-DDPG on the Jensen plant, PyWake before and after"
    )
    parser.add_argument(
        "--cpu-time", action="store_true", help="PAMA-DDPG's steps per CPU second (with --engines)"
    )
    args = parser.parse_args()
    hogs = [multiprocessing.Process(target=_spin, daemon=True) for _ in range(args.hog)]
    for hog in hogs:
        hog.start()
    print(
        f"python {platform.python_version()}, torch {th.__version__}, sb3_wsis {sb3_wsis.__version__}, "
        f"net {args.net}, batch {args.batch}, {args.steps} timed steps x {args.repeats} repeats, "
        f"{args.hog} busy processes beside"
    )
    try:
        if args.engines:
            engines(args)
        elif args.before_after:
            args.threads, args.adam = 0, "default"
            report("before (torch defaults)", args, *measure(args))
            args.threads, args.adam = 1, "fused"
            report("after (1 thread, fused Adam)", args, *measure(args))
        else:
            report("measured", args, *measure(args))
    finally:
        for hog in hogs:
            hog.terminate()


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
