"""The jobs of a reproduction of the seed's section 4, from its :class:`Settings`.

1. Comparison (section 4.2, Fig. 5): the baselines and DDPG, MA-DDPG and PAMA-DDPG (each seed
   trained, then its best validation model tested) on the test days.
2. Model completeness (section 4.3, Fig. 6): PAMA-DDPG trained without the wake model
   (``wake.enabled: false``: in that world the upper level's optimum is the analytical
   ``cos(yaw)/3``) and without the degradation cost (``degradation.enabled: false``), both
   tested in the complete model.
3. PINN efficiency (section 4.4, Fig. 7): every checkpoint of the comparison's MA-DDPG and
   PAMA-DDPG runs played on the seed's fixed five-minute sequence.
4. Robustness (section 4.6, Tables 2-3): PAMA-DDPG trained and tested with each beta1 and each
   efficiency eta (the default values reuse the comparison's runs).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from sb3_wsis.reproduce.jobs import Job
from sb3_wsis.reproduce.settings import (
    BASELINES,
    BETA1_VALUES,
    CURVED,
    ETA_VALUES,
    LEARNED,
    SEED_SEQUENCE,
    ZOO_PRESET,
    Settings,
    zoo_config,
)
from sb3_wsis.system.config import load_config

TASKS = "sb3_wsis.reproduce.tasks"


@dataclass(frozen=True)
class Variant:
    """A learned method trained and tested under config overrides.

    :param key: folder name of the variant (``comparison``, ``no-wake``, ``beta1-0.5``, ...).
    :param algo: the method.
    :param train_overrides: system config keys changed for training.
    :param test_overrides: system config keys changed for testing.
    :param seeds: how many seeds.
    """

    key: str
    algo: str
    train_overrides: dict[str, Any] = field(default_factory=dict)
    test_overrides: dict[str, Any] = field(default_factory=dict)
    seeds: int = 1


def variants(settings: Settings) -> list[Variant]:
    """Every trained variant of the reproduction's parts."""
    out: list[Variant] = []
    if "comparison" in settings.parts:
        out += [Variant("comparison", algo, seeds=settings.seeds) for algo in LEARNED]
    if "completeness" in settings.parts:
        out.append(Variant("no-wake", "pama_ddpg", {"wake.enabled": False}, seeds=settings.seeds))
        out.append(
            Variant("no-degradation", "pama_ddpg", {"degradation.enabled": False}, seeds=settings.seeds)
        )
    if "robustness" not in settings.parts:
        return out
    default = load_config(settings.preset)
    for beta1 in BETA1_VALUES:
        if beta1 != default.reward.beta1:
            o = {"reward.beta1": beta1}
            out.append(Variant(f"beta1-{beta1:g}", "pama_ddpg", o, o, seeds=settings.robustness_seeds))
    for eta in ETA_VALUES:
        if eta != default.battery.eta_charge:
            o = {"battery.eta_charge": eta, "battery.eta_discharge": eta}
            out.append(Variant(f"eta-{eta:g}", "pama_ddpg", o, o, seeds=settings.robustness_seeds))
    return out


def train_key(variant: Variant, seed: int) -> str:
    """Job key (and folder) of one training."""
    return f"train/{variant.key}/{variant.algo}/seed{seed}"


def test_key(variant: Variant, seed: int) -> str:
    """Job key (and folder) of the test of one training."""
    return f"test/{variant.key}/{variant.algo}/seed{seed}"


def build_jobs(settings: Settings) -> list[Job]:
    """All jobs of a reproduction, with their dependencies."""
    cfg = load_config(settings.preset)
    f = cfg.episode.f
    common = {"preset": settings.preset, "days": settings.test_days, "minutes": settings.test_minutes}
    jobs = [Job(f"baseline/{name}", f"{TASKS}:eval_baseline", {"name": name, **common}) for name in BASELINES]
    save_every = max(settings.minutes // settings.curve_points, 1)
    for v in variants(settings):
        config_path = str(zoo_config(v.algo, settings))
        params = [] if settings.preset == ZOO_PRESET else [f"env_kwargs.config:{settings.preset}"]
        params += [
            f"env_kwargs.config_overrides.{k}:{str(val).lower()}" for k, val in v.train_overrides.items()
        ]
        curve = v.key == "comparison" and v.algo in CURVED
        if curve:
            params += [f"save_freq:{save_every}", f"keep_checkpoints:{settings.curve_points + 1}"]
        if settings.eval_every:
            # ddpg counts f-minute decisions, the bi-level trainers minutes.
            every = settings.eval_every // f if v.algo == "ddpg" else settings.eval_every
            params.append(f"eval_freq:{max(every, 1)}")
        params += list(settings.extra_params)
        for seed in range(v.seeds):
            train = train_key(v, seed)
            jobs.append(
                Job(
                    train,
                    f"{TASKS}:train_agent",
                    {
                        "algo": v.algo,
                        "config_path": config_path,
                        "seed": seed,
                        "minutes": settings.minutes,
                        "f": f,
                        "params": params,
                    },
                )
            )
            name = v.algo if v.key == "comparison" else f"{v.algo} ({v.key})"
            jobs.append(
                Job(
                    test_key(v, seed),
                    f"{TASKS}:eval_policy",
                    {"name": name, **common, "overrides": v.test_overrides},
                    deps=(train,),
                )
            )
            if curve:
                jobs.append(
                    Job(
                        f"curve/{v.algo}/seed{seed}",
                        f"{TASKS}:pinn_curve",
                        {"preset": settings.preset, "speeds": list(SEED_SEQUENCE)},
                        deps=(train,),
                    )
                )
    return jobs
