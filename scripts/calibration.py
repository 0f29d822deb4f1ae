"""The calibration tables of docs/calibration.md: the test days without a battery.

    python scripts/calibration.py

Per preset (and for two sensitivity variants of the realistic one), per test day: energy, FS,
VO, the largest one-minute ramp and the 10-minute window violations of the no-battery plant
with greedy inductions, as ``wsis demo`` plays it. Then, for the realistic plant and the PyWake
one (``realistic-hifi``), the farm energy of three static upper levels with no battery: greedy,
the wake-aware optimum planned on the Jensen model (what MPC plays) and the same optimisation run
on the plant itself (the most a static upper level can make there).
"""

from __future__ import annotations

from sb3_wsis.controllers.base import GreedyUpper, Team
from sb3_wsis.controllers.wake_steering import WakeSteeringUpper
from sb3_wsis.envs.days import DaySource
from sb3_wsis.evaluation.runner import play_day
from sb3_wsis.system.config import load_config

VARIANTS = {
    "seed": ("seed", {}),
    "realistic": ("realistic", {}),
    "realistic-hifi": ("realistic-hifi", {}),
    "realistic, 10 turbines": ("realistic", {"farm.n_turbines": 10}),
    "realistic, fixed direction along the row": (
        "realistic",
        {"data.direction": "fixed", "data.fixed_direction": 205.0},
    ),
}


def main() -> None:
    for label, (preset, overrides) in VARIANTS.items():
        cfg = load_config(preset, overrides)
        print(f"\n{label}\n")
        print("| day | energy (MWh) | FS (MW) | VO (min) | largest ramp (MW/min) | 10-min violations |")
        print("|---|---|---|---|---|---|")
        for day in DaySource(cfg, "test").fixed_days():
            m = play_day(cfg, day, Team(name="no battery")).metrics
            print(
                f"| {day.name} | {m['energy_mwh']:.1f} | {m['FS']:.1f} | {m['VO']} | {m['max_ramp']:.2f} | "
                f"{m['window_violations']} |"
            )
    upper_levels()


def upper_levels() -> None:
    """Energy of the static upper levels on each plant (no battery)."""
    teams = {
        "greedy": lambda: Team(upper=GreedyUpper(), name="greedy"),
        "Jensen-planned": lambda: Team(upper=WakeSteeringUpper(), name="wake"),
        "plant-optimal": lambda: Team(upper=WakeSteeringUpper(model="plant"), name="plant-wake"),
    }
    for preset in ("realistic", "realistic-hifi"):
        cfg = load_config(preset)
        days = DaySource(cfg, "test").fixed_days()
        print(f"\n{preset}: farm energy (MWh) of the static upper levels, no battery\n")
        print("| day | " + " | ".join(teams) + " | plant-optimal / Jensen-planned |")
        print("|---|" + "---|" * (len(teams) + 1))
        totals = dict.fromkeys(teams, 0.0)
        for day in days:
            energy = {k: play_day(cfg, day, make()).metrics["energy_mwh"] for k, make in teams.items()}
            for k, v in energy.items():
                totals[k] += v
            gain = energy["plant-optimal"] / energy["Jensen-planned"]
            print(f"| {day.name} | " + " | ".join(f"{v:.2f}" for v in energy.values()) + f" | {gain:.4f} |")
        mean = {k: v / len(days) for k, v in totals.items()}
        gain = mean["plant-optimal"] / mean["Jensen-planned"]
        print("| mean | " + " | ".join(f"{v:.2f}" for v in mean.values()) + f" | {gain:.4f} |")


if __name__ == "__main__":
    main()
