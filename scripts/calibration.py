"""The calibration tables of docs/calibration.md: the test days without a battery.

    python scripts/calibration.py

Per preset (and for two sensitivity variants of the realistic one), per test day: energy, FS,
VO, the largest one-minute ramp and the 10-minute window violations of the no-battery plant
with greedy inductions, as ``wsis demo`` plays it.
"""

from __future__ import annotations

from sb3_wsis.controllers.base import Team
from sb3_wsis.envs.config import load_config
from sb3_wsis.envs.days import DaySource
from sb3_wsis.evaluation.runner import play_day

VARIANTS = {
    "seed": ("seed", {}),
    "realistic": ("realistic", {}),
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


if __name__ == "__main__":
    main()
