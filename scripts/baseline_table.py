"""Every registered baseline on the four test days: the table of docs/baselines.md.

    python scripts/baseline_table.py [--preset realistic] [--out runs/baselines]

Each controller's run folder is written under ``--out`` (as ``wsis eval`` would), and one
Markdown table is printed: per day and on average, the objective as a share of the oracle's,
total profit, FS, VO and discharged energy, and profit, FS and VO relative to MPC.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sb3_wsis.controllers.registry import controller_names, make_team
from sb3_wsis.envs.days import DaySource
from sb3_wsis.evaluation.evaluate import evaluate, write_run
from sb3_wsis.system.config import load_config


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--preset", default="realistic")
    parser.add_argument("--out", type=Path, default=Path("runs/baselines"))
    args = parser.parse_args()
    cfg = load_config(args.preset)
    source = DaySource(cfg, "test")
    days = [source.get(n) for n in source.names]
    runs = {}
    for name in controller_names():
        runs[name] = evaluate(cfg, days, lambda n=name: make_team(n, cfg), name=name)
    for name, ev in runs.items():
        ev.baselines = {b: runs[b].per_day for b in ("no-battery", "mpc", "oracle")}
        write_run(args.out / name, ev)
    print(f"Preset `{cfg.name}`; objective = revenue - degradation - penalty ($).\n")
    header = ["day", "controller", "objective / oracle", "profit ($)", "profit / MPC", "FS (MW)", "FS / MPC"]
    header += ["VO", "VO / MPC", "discharge (MWh)"]
    print("| " + " | ".join(header) + " |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for day in [*source.names, "mean"]:
        for name, ev in runs.items():
            m = ev.mean if day == "mean" else ev.per_day[day]
            rel_o = ev.relative_to("oracle")[day]
            rel_m = ev.relative_to("mpc")[day]

            def ratio(rel: dict[str, float], key: str) -> str:
                return f"{rel[key]:.3f}" if key in rel else "-"

            print(
                f"| {day} | {name} | {ratio(rel_o, 'objective')} | {m['total_profit']:,.0f} | "
                f"{ratio(rel_m, 'total_profit')} | {m['FS']:.1f} | {ratio(rel_m, 'FS')} | {m['VO']:.1f} | "
                f"{ratio(rel_m, 'VO')} | {m['discharge_mwh']:.2f} |"
            )


if __name__ == "__main__":
    main()
