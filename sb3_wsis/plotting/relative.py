"""Relative metrics of several controllers against a baseline (seed Figs. 5 and 6).

One panel per metric; on the x axis the days and their mean, one bar per controller, and a
line at 1 (the baseline). The seed reports PAMA-DDPG, MA-DDPG and DDPG over MPC (Fig. 5) and
the model variants over the complete model (Fig. 6) this way.

A ratio comes from the run's own ``metrics.json`` (``relative[baseline]``, computed at
evaluation time) when it has one; otherwise from the baseline's run among the inputs, the same
way :meth:`sb3_wsis.evaluation.evaluate.Evaluation.relative_to` does it: per day the ratio of
the day's metrics, for ``mean`` the ratio of the means over days.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import to_rgb
from matplotlib.container import BarContainer
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from sb3_wsis.evaluation.metrics import LOWER_IS_BETTER
from sb3_wsis.plotting.common import PlotError, controller_colours, new_figure, set_title, styled

#: The seed's three relative metrics.
DEFAULT_RELATIVE_METRICS = ("total_profit", "FS", "VO")
#: Name of the group that holds the ratio of the means over days.
MEAN = "mean"
#: Display name and unit of the metrics a reader is likely to ask for.
METRIC_LABELS: dict[str, tuple[str, str]] = {
    "total_profit": ("Total profit", "$"),
    "revenue": ("Revenue", "$"),
    "objective": ("Objective", "$"),
    "degradation_cost": ("Degradation cost", "$"),
    "penalty": ("Penalty", "$"),
    "FS": ("FS, fluctuation severity", "MW"),
    "VO": ("VO, violation minutes", "min"),
    "max_ramp": ("Largest ramp", "MW/min"),
    "window_violations": ("Window violations", "min"),
    "energy_mwh": ("Farm energy", "MWh"),
    "grid_energy_mwh": ("Grid energy", "MWh"),
    "charge_mwh": ("Charged energy", "MWh"),
    "discharge_mwh": ("Discharged energy", "MWh"),
    "cycles": ("Equivalent full cycles", ""),
}

#: Up to this many bars per panel carry their value (more would overlap).
MAX_VALUE_LABELS = 40

Table = dict[str, dict[str, dict[str, float]]]


def _ratio(value: Any, base: Any) -> float:
    """``value / base``, NaN where it is undefined (a base of 0, a missing number)."""
    try:
        v, b = float(value), float(base)
    except (TypeError, ValueError):
        return math.nan
    return v / b if b != 0 and math.isfinite(v) and math.isfinite(b) else math.nan


def _mean_of(run: Mapping[str, Any], metric: str) -> float:
    if isinstance(run.get(MEAN), dict) and metric in run[MEAN]:
        return float(run[MEAN][metric])
    values = [float(m[metric]) for m in run["days"].values() if metric in m]
    return float(np.mean(values)) if values else math.nan


def available_baselines(metrics_by_controller: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Names that can serve as a baseline: the runs themselves and their ``relative`` keys."""
    names = dict.fromkeys(metrics_by_controller)
    for run in metrics_by_controller.values():
        names.update(dict.fromkeys(run.get("relative") or {}))
    return list(names)


def relative_table(
    metrics_by_controller: Mapping[str, Mapping[str, Any]],
    baseline: str,
    metrics: Sequence[str] = DEFAULT_RELATIVE_METRICS,
    days: Sequence[str] | None = None,
) -> Table:
    """Each controller's metrics over the baseline's, per day and for the mean.

    :param metrics_by_controller: label to the content of its ``metrics.json``.
    :param baseline: the baseline's name: a key of the runs' ``relative`` or a label.
    :param metrics: the metrics.
    :param days: the days (default every day of any run, in order of appearance, then ``mean``;
        the mean over all days is left out when the days are chosen).
    :return: label to group (each day, then ``mean``) to metric to ratio; NaN where undefined.
    :raises PlotError: if a run has no ratio against ``baseline`` and the baseline's run is not
        among the inputs.
    """
    # The mean is over every day of the runs: it belongs beside the days only when all are shown.
    groups = [*days] if days is not None else []
    if days is None:
        days = list(dict.fromkeys(d for run in metrics_by_controller.values() for d in run["days"]))
        groups = [*days, MEAN]
    base_run = metrics_by_controller.get(baseline)
    table: Table = {}
    for label, run in metrics_by_controller.items():
        stored = (run.get("relative") or {}).get(baseline)
        if label == baseline:
            stored = None  # its own ratios are 1 wherever its metric is non-zero
        if stored is None and base_run is None:
            raise PlotError(
                f"baseline {baseline!r} is not available for {label!r}: its metrics.json has "
                f"relative metrics against {', '.join(run.get('relative') or {}) or 'nothing'} and no "
                f"run named {baseline!r} is among the inputs; choose a baseline from "
                f"{', '.join(available_baselines(metrics_by_controller))}"
            )
        rows: dict[str, dict[str, float]] = {}
        for group in groups:
            if stored is not None:
                # metrics.json leaves out ratios whose base is 0: they stay NaN here too.
                rows[group] = {m: float(stored.get(group, {}).get(m, math.nan)) for m in metrics}
            elif group == MEAN:
                assert base_run is not None
                rows[group] = {m: _ratio(_mean_of(run, m), _mean_of(base_run, m)) for m in metrics}
            else:
                assert base_run is not None
                mine, base = run["days"].get(group, {}), base_run["days"].get(group, {})
                rows[group] = {m: _ratio(mine.get(m), base.get(m)) for m in metrics}
        table[label] = rows
    return table


def baseline_means(
    metrics_by_controller: Mapping[str, Mapping[str, Any]],
    baseline: str,
    table: Table,
    metrics: Sequence[str],
) -> dict[str, float]:
    """The baseline's own mean of each metric, to print its scale beside the ratios.

    From the baseline's run when it is among the inputs, else recovered from a run's mean and
    its ratio of means (``mean / ratio``); NaN when neither is known.
    """
    if baseline in metrics_by_controller:
        return {m: _mean_of(metrics_by_controller[baseline], m) for m in metrics}
    out = {}
    for m in metrics:
        out[m] = math.nan
        for label, run in metrics_by_controller.items():
            ratio = table[label].get(MEAN, {}).get(m, math.nan)
            if math.isfinite(ratio) and ratio != 0:
                out[m] = _mean_of(run, m) / ratio
                break
    return out


def mean_over_seeds(name: str, preset: str, per_seed: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """A method's runs over several seeds as one ``metrics.json``-like mapping, for
    :func:`plot_relative_bars`: each day's metrics are the mean over the seeds, ``mean`` the
    mean of those over the days (the reproduction's Figs. 5 and 6).

    :param name: the method, the mapping's ``controller``.
    :param preset: the config preset the runs played.
    :param per_seed: each seed's ``metrics.json``-like mapping (its ``days``); all have the days
        and metrics of the first.
    """
    days = list(per_seed[0]["days"])
    keys = list(per_seed[0]["days"][days[0]])
    avg = {d: {k: float(np.mean([r["days"][d][k] for r in per_seed])) for k in keys} for d in days}
    mean = {k: float(np.mean([avg[d][k] for d in days])) for k in keys}
    return {"controller": name, "preset": preset, "days": avg, "mean": mean, "relative": {}}


def _format_value(value: float, unit: str) -> str:
    if not math.isfinite(value):
        return "n/a"
    text = f"{value:,.0f}" if abs(value) >= 100 else f"{value:.3g}"
    return f"{text} {unit}".strip() if unit != "$" else f"${text}"


def _label_bars(ax: Axes, bars: BarContainer, values: np.ndarray, span: float) -> None:
    """Write each bar's ratio: ratios near 1 differ by a few per cent, which a bar cannot show.

    Inside a tall bar (in white, clear of the line at 1 that would cross a label on top),
    above a short one.
    """
    inside = np.abs(values) >= 0.25 * span
    red, green, blue = to_rgb(bars.patches[0].get_facecolor()) if bars.patches else (0.0, 0.0, 0.0)
    # Dark text on light bars (the yellows and pastels of the palette), white on dark ones.
    ink = "0.1" if 0.299 * red + 0.587 * green + 0.114 * blue > 0.6 else "white"
    for bar, value, within in zip(bars, values, inside, strict=True):
        x = bar.get_x() + bar.get_width() / 2
        y = value / 2 if within else value
        ax.annotate(
            f"{value:.2f}",
            (x, y),
            xytext=(0, 0 if within else 2),
            textcoords="offset points",
            ha="center",
            va="center" if within else "bottom",
            rotation=90,
            fontsize=7,
            color=ink if within else "0.2",
            zorder=4,
        )


@styled
def plot_relative_bars(
    metrics_by_controller: Mapping[str, Mapping[str, Any]],
    baseline: str,
    metrics: Sequence[str] = DEFAULT_RELATIVE_METRICS,
    days: Sequence[str] | None = None,
    title: str | None = None,
) -> Figure:
    """Grouped bars of relative metrics, one panel per metric (seed Figs. 5 and 6).

    Groups are the days and their mean (the ratio of the means over days), one bar per
    controller in the order given with the baseline first; the dashed line at 1 is the
    baseline. A ratio that is undefined (the baseline's metric is 0, e.g. VO on a calm day) is
    marked ``n/a`` instead of a bar.

    :param metrics_by_controller: label to the content of its ``metrics.json``.
    :param baseline: the baseline's name (see :func:`relative_table`).
    :param metrics: the metrics, one panel each.
    :param days: the days (default every day of any run).
    :param title: the figure's title (default names the baseline).
    :raises PlotError: on no runs, no metrics, or a missing baseline.
    """
    if not metrics_by_controller:
        raise PlotError("relative bars need at least one run's metrics")
    if not metrics:
        raise PlotError("relative bars need at least one metric, e.g. total_profit, FS, VO")
    table = relative_table(metrics_by_controller, baseline, metrics, days)
    labels = sorted(table, key=lambda name: name != baseline)  # stable: baseline first, rest as given
    groups = list(next(iter(table.values())))
    with_mean = MEAN in groups
    means = baseline_means(metrics_by_controller, baseline, table, metrics)
    colours = controller_colours(labels)

    fig = new_figure(max(7.0, 1.0 + 0.35 * len(groups) * len(labels)), 2.7 * len(metrics) + 1.0)
    axes = fig.subplots(len(metrics), 1, sharex=True, squeeze=False)[:, 0]
    centres = np.arange(len(groups), dtype=np.float64)
    width = 0.8 / len(labels)
    show_values = len(labels) * len(groups) <= MAX_VALUE_LABELS
    for ax, metric in zip(axes, metrics, strict=True):
        name, unit = METRIC_LABELS.get(metric, (metric, ""))
        better = "lower" if metric in LOWER_IS_BETTER else "higher"
        bar_values: list[tuple[BarContainer, np.ndarray]] = []
        for k, label in enumerate(labels):
            offsets = centres - 0.4 + width * (k + 0.5)
            values = np.array([table[label][g][metric] for g in groups], dtype=np.float64)
            ok = np.isfinite(values)
            bars = ax.bar(offsets[ok], values[ok], width * 0.92, color=colours[label], zorder=2)
            if show_values:
                bar_values.append((bars, values[ok]))
            for x in offsets[~ok]:
                # In axes height units, so the mark sits on the floor whatever the scale.
                ax.text(
                    x,
                    0.02,
                    "n/a",
                    rotation=90,
                    ha="center",
                    va="bottom",
                    fontsize=7,
                    transform=ax.get_xaxis_transform(),
                    color="0.35",
                )
        ax.axhline(1.0, color="0.15", ls="--", lw=1.0, zorder=3)
        heading = f"{name} ({better} is better)"
        if with_mean:
            # Separates the per-day groups from their mean.
            ax.axvline(len(groups) - 1.5, color="0.6", lw=0.8, ls=":")
            # The seed quotes MPC's base values beside its ratios: the scale of a ratio.
            heading += f"; {baseline} mean = {_format_value(means[metric], unit)}"
        bottom, top = ax.get_ylim()
        ax.set_ylim(min(0.0, bottom), top)
        for bars, values in bar_values:
            _label_bars(ax, bars, values, top - min(0.0, bottom))
        ax.set_ylabel(f"ratio to {baseline}")
        ax.set_title(heading)
        ax.grid(axis="x", visible=False)
    axes[-1].set_xticks(centres, groups)
    axes[-1].set_xlabel("day, and the ratio of the means over days" if with_mean else "day")
    # Built by hand: a controller with no finite bar in the first panel must still be listed.
    handles = [Patch(color=colours[label], label=label) for label in labels]
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(labels), 6), frameon=False)
    presets = [str(run.get("preset")) for run in metrics_by_controller.values() if run.get("preset")]
    set_title(fig, title or f"Metrics relative to {baseline}", presets)
    return fig
