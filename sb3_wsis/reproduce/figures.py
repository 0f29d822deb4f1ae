"""Which results make which figure of a reproduction's report, and where each is written.

The drawing is :mod:`sb3_wsis.plotting`'s; this module picks the collected results each figure
shows and writes it into the report's ``figures/`` folder as PNG:

- ``fig4_wind``: the test days' wind, from the no-battery baseline's records (seed Fig. 4);
- ``fig5_comparison``: every method relative to MPC, learned ones averaged over seeds (Fig. 5);
- ``fig6_completeness``: PAMA-DDPG without the wake model or the degradation cost relative to
  the complete one (Fig. 6);
- ``fig7_pinn``: the checkpoint curves on the seed's fixed sequence (Fig. 7);
- ``fig8_battery_low`` / ``_high``: PAMA-DDPG's battery over the 100 minutes of the low and
  high days where the no-battery plant breaks the ramp limit most (Fig. 8).

A figure whose results are missing is left out.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from sb3_wsis.plotting import (
    CHECKPOINT_PANELS,
    SeedCurve,
    busiest_window,
    mean_over_seeds,
    plot_checkpoint_curves,
    plot_day,
    plot_relative_bars,
    plot_wind_profiles,
    save_figure,
)
from sb3_wsis.reproduce.collect import Collected, run_folder
from sb3_wsis.reproduce.settings import LEARNED, Settings
from sb3_wsis.reproduce.tables import mean_curve
from sb3_wsis.system.config import load_config

#: The report's figure format.
FORMATS = ("png",)


def _bars(
    named: Mapping[str, Sequence[Mapping[str, Any]]], preset: str, baseline: str, path: Path
) -> list[Path]:
    metrics = {n: mean_over_seeds(n, preset, rs) for n, rs in named.items() if rs}
    if baseline not in metrics or len(metrics) < 2:
        return []
    return save_figure(plot_relative_bars(metrics, baseline=baseline), path, formats=FORMATS)


def _curve_figure(c: Collected, preset: str, path: Path) -> list[Path]:
    if not any(c.curves.values()):
        return []
    curves: dict[str, dict[str, SeedCurve]] = {}
    for algo, runs in c.curves.items():
        curves[algo] = {}
        for key, _ in CHECKPOINT_PANELS:
            steps, mean, std = mean_curve(runs, key)
            if steps.size:
                curves[algo][key] = SeedCurve(steps, mean, mean - std, mean + std, len(runs))
    title = "Learning on the seed's fixed 5-minute sequence (mean +- 1 std over seeds)"
    return save_figure(plot_checkpoint_curves(curves, title, preset), path, formats=FORMATS)


def _day_figures(settings: Settings, c: Collected, out: Path) -> list[Path]:
    base = c.baselines.get("no-battery")
    tests = c.learned.get(("comparison", "pama_ddpg"), [])
    # The first seed whose test finished (seed 0 unless it failed).
    first = next(((s, t) for s, t in enumerate(tests) if t is not None), None)
    if base is None or first is None:
        return []
    seed, test = first
    raw = pd.read_csv(run_folder(base) / "records.csv")
    records = pd.read_csv(run_folder(test) / "records.csv")
    # The limit the runs were played with: the window is chosen, and the ramp line drawn, by it.
    ramp_limit = load_config(settings.preset).grid.ramp_limit
    paths: list[Path] = []
    for day in ("low", "high"):
        frame = raw[raw["day"] == day]
        if frame.empty:
            continue
        start, window = busiest_window(frame["P_FG"].to_numpy(), ramp_limit)
        fig = plot_day(
            records,
            day,
            start=start,
            minutes=window,
            ramp_limit=ramp_limit,
            controller=f"pama_ddpg (seed {seed})",
        )
        paths += save_figure(fig, out / f"fig8_battery_{day}", formats=FORMATS)
    return paths


def figures(settings: Settings, c: Collected, out: Path) -> list[Path]:
    """Write every figure the collected results allow into ``out``; return their paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    if "no-battery" in c.baselines:
        records = pd.read_csv(run_folder(c.baselines["no-battery"]) / "records.csv")
        paths += save_figure(
            plot_wind_profiles(records, preset=settings.preset), out / "fig4_wind", formats=FORMATS
        )
    named: dict[str, list[Mapping[str, Any]]] = {n: [r] for n, r in c.baselines.items()}
    for algo in LEARNED:
        named[algo] = [r for r in c.learned.get(("comparison", algo), []) if r is not None]
    paths += _bars(named, settings.preset, "mpc", out / "fig5_comparison")
    ablation = {
        "pama_ddpg": [r for r in c.learned.get(("comparison", "pama_ddpg"), []) if r],
        "no wake model": [r for r in c.learned.get(("no-wake", "pama_ddpg"), []) if r],
        "no degradation": [r for r in c.learned.get(("no-degradation", "pama_ddpg"), []) if r],
    }
    paths += _bars(ablation, settings.preset, "pama_ddpg", out / "fig6_completeness")
    paths += _curve_figure(c, settings.preset, out / "fig7_pinn")
    paths += _day_figures(settings, c, out)
    return paths


__all__ = ["FORMATS", "figures"]
