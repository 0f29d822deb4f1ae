"""Learning curves over seeds (seed Fig. 7: mean over 10 runs, standard deviation shaded).

Each run (label) has several training logs, one per seed. Seeds rarely log at the same steps
(episodes end at different times, evaluations may be offset), so each seed's curve is linearly
interpolated onto a common grid before the mean and the band are taken: the grid is every step
any seed logged inside the range all seeds cover, so seeds that do log at the same steps are
averaged exactly, without interpolation.

:func:`plot_checkpoint_curves` draws curves its caller has already aggregated: a reproduction's
checkpoints, which every seed plays at the same steps (Fig. 7 of ``wsis reproduce``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import EngFormatter, FuncFormatter, MaxNLocator

from sb3_wsis.plotting.common import PlotError, controller_colours, new_figure, set_title, styled
from sb3_wsis.plotting.loaders import AGENT_FOLDERS, TrainingLog, load_training_log

#: Band definitions: ``std`` is mean +- one (population) standard deviation over seeds, as in
#: the seed's Fig. 7; ``minmax`` spans the lowest to the highest seed.
BANDS = ("std", "minmax")
#: What ``wsis plot`` draws from a training log when no column is asked for, in panel order
#: (each where some log has it).
DEFAULT_LEARNING_COLUMNS = (
    # The seed's Fig. 7: reward, total profit and fluctuation.
    "eval/mean_reward",
    "eval/total_profit",
    "eval/FS",
    "rollout/ep_rew_mean",
    "train/actor_loss",
    "train/critic_loss",
    "train/physics_loss",
)
#: Units of the y axis of the usual columns (rewards are the environments' scaled dollars).
COLUMN_UNITS = {
    "eval/mean_reward": "return (scaled $)",
    "rollout/ep_rew_mean": "return (scaled $)",
    "eval/total_profit": "total profit ($)",
    "eval/FS": "FS (MW)",
    "eval/VO": "VO (minutes)",
    "eval/objective": "objective ($)",
    "train/actor_loss": "loss",
    "train/critic_loss": "loss",
    "train/physics_loss": "loss (ramp-limit units squared)",
}
#: What one timestep is for each agent of a bi-level run: the farm agent decides every f minutes.
AXIS_LABELS = {
    "upper": "farm-agent decisions (one every f minutes)",
    "lower": "training minutes (battery-agent steps)",
    "joint": "joint-agent decisions (one every f minutes)",
}
#: Panels of :func:`plot_checkpoint_curves`: a checkpoint point's key and its axis label.
CHECKPOINT_PANELS = (("reward", "reward ($)"), ("profit", "total profit ($)"), ("FS", "FS (MW)"))
#: Panel titles of SB3's usual columns; any other column is titled by its name.
COLUMN_TITLES = {
    "eval/mean_reward": "Evaluation return (mean over episodes)",
    "rollout/ep_rew_mean": "Training episode return (mean of last 100)",
    "eval/total_profit": "Evaluation total profit",
    "eval/FS": "Evaluation fluctuation severity FS",
    "eval/VO": "Evaluation violations VO",
    "eval/objective": "Evaluation objective",
    "train/actor_loss": "Actor loss",
    "train/critic_loss": "Critic loss",
    "train/physics_loss": "Physics (PINN) loss",
}


@dataclass(frozen=True)
class SeedCurve:
    """A curve aggregated over seeds.

    :param steps: the common grid of timesteps.
    :param mean: the mean over seeds at each step.
    :param low: the band's lower edge.
    :param high: the band's upper edge.
    :param n_seeds: how many seeds were aggregated.
    """

    steps: np.ndarray
    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray
    n_seeds: int


def aggregate_seeds(curves: Sequence[tuple[np.ndarray, np.ndarray]], band: str = "std") -> SeedCurve:
    """Mean and band over seeds on a common grid (see the module docstring).

    :param curves: ``(steps, values)`` per seed, steps increasing.
    :param band: ``"std"`` or ``"minmax"`` (:data:`BANDS`).
    :raises PlotError: on no curves, an unknown band, or seeds whose step ranges do not overlap.
    """
    if band not in BANDS:
        raise PlotError(f"unknown band {band!r}; choose from {', '.join(BANDS)}")
    curves = [(np.asarray(x, np.float64), np.asarray(y, np.float64)) for x, y in curves if len(x)]
    if not curves:
        raise PlotError("no learning curve to aggregate")
    lo = max(float(x[0]) for x, _ in curves)
    hi = min(float(x[-1]) for x, _ in curves)
    if lo > hi:
        raise PlotError(
            f"the seeds' logged timesteps do not overlap (latest start {lo:g}, earliest end {hi:g}): "
            "nothing to average"
        )
    grid = np.unique(np.concatenate([x[(x >= lo) & (x <= hi)] for x, _ in curves]))
    values = np.vstack([np.interp(grid, x, y) for x, y in curves])
    mean = values.mean(axis=0)
    if band == "std":
        spread = values.std(axis=0)
        low, high = mean - spread, mean + spread
    else:
        low, high = values.min(axis=0), values.max(axis=0)
    return SeedCurve(steps=grid, mean=mean, low=low, high=high, n_seeds=len(curves))


def _as_logs(runs: Mapping[str, Sequence[str | Path | TrainingLog]]) -> dict[str, list[TrainingLog]]:
    if not runs:
        raise PlotError("learning curves need at least one run (a label and its log folders)")
    out = {}
    for label, logs in runs.items():
        if not logs:
            raise PlotError(f"run {label!r} has no log folder")
        out[label] = [log if isinstance(log, TrainingLog) else load_training_log(log) for log in logs]
    return out


def _panels(logs: Mapping[str, list[TrainingLog]], columns: Sequence[str]) -> list[tuple[str, str]]:
    """``(agent, column)`` pairs some log has, column-major in the order asked.

    An ``eval/*`` column the run's top level has (its ``evaluations.npz``) is the evaluation of
    the whole team: the copy an agent's logger also recorded is not drawn a second time.
    """
    found = {a for group in logs.values() for log in group for a in log.agents}
    order = ["", *AGENT_FOLDERS]
    # The top-level log first, then the agents in the bi-level order, then any other.
    agents = sorted(found, key=lambda a: (order.index(a) if a in order else len(order), a))
    out: list[tuple[str, str]] = []
    for column in columns:
        having = [
            agent
            for agent in agents
            if any(log.series(column, agent) is not None for group in logs.values() for log in group)
        ]
        if column.startswith("eval/") and "" in having:
            having = [""]
        out.extend((agent, column) for agent in having)
    return out


def available_columns(logs: Mapping[str, Sequence[TrainingLog]]) -> list[str]:
    """Every plottable column of the logs, agent-qualified (``lower: train/actor_loss``)."""
    out: dict[str, None] = {}
    for group in logs.values():
        for log in group:
            for agent in log.agents:
                out.update(dict.fromkeys(f"{agent}: {c}" if agent else c for c in log.columns(agent)))
    return list(out)


@styled
def plot_learning_curves(
    runs: Mapping[str, Sequence[str | Path | TrainingLog]],
    y: str | Sequence[str] = "eval/mean_reward",
    band: str = "std",
    title: str | None = None,
) -> Figure:
    """Mean over seeds with a shaded band against timesteps, one panel per column and agent.

    :param runs: label (a method, e.g. ``"PAMA-DDPG"``) to its seeds' log folders or loaded
        :class:`~sb3_wsis.plotting.loaders.TrainingLog`.
    :param y: the column(s) of ``progress.csv`` (or ``eval/mean_reward`` from
        ``evaluations.npz``); a column several agents log gets one panel per agent.
    :param band: ``"std"`` (mean +- one standard deviation, as the seed) or ``"minmax"``.
    :param title: the figure's title.
    :raises PlotError: if no log has any of the columns (the message lists what they have).
    """
    if band not in BANDS:
        raise PlotError(f"unknown band {band!r}; choose from {', '.join(BANDS)}")
    logs = _as_logs(runs)
    columns = [y] if isinstance(y, str) else list(y)
    panels = _panels(logs, columns)
    if not panels:
        raise PlotError(
            f"no training log has the column(s) {', '.join(columns)}; they have "
            f"{', '.join(available_columns(logs)) or 'no numeric column'}"
        )
    colours = controller_colours(logs)
    # Two columns for 2 and 4 panels (a 2x2 square rather than a row of 3 and one orphan).
    ncols = 2 if len(panels) in (2, 4) else min(len(panels), 3)
    nrows = math.ceil(len(panels) / ncols)
    fig = new_figure(4.6 * ncols + 0.4, 3.2 * nrows + 1.1)
    grid = fig.subplots(nrows, ncols, squeeze=False)
    for k, (agent, column) in enumerate(panels):
        ax = grid[k // ncols][k % ncols]
        for label, group in logs.items():
            curves = [s for s in (log.series(column, agent) for log in group) if s is not None]
            if not curves:
                continue
            curve = aggregate_seeds(curves, band)
            colour = colours[label]
            ax.plot(
                curve.steps, curve.mean, color=colour, lw=1.5, marker="." if len(curve.steps) < 30 else None
            )
            if curve.n_seeds > 1:
                ax.fill_between(curve.steps, curve.low, curve.high, color=colour, alpha=0.22, lw=0)
        heading = COLUMN_TITLES.get(column, column)
        ax.set_title(f"{agent} agent: {heading}" if agent else heading)
        ax.set_ylabel(COLUMN_UNITS.get(column, column))
        ax.set_xlabel(AXIS_LABELS.get(agent, "training steps (minutes; ddpg: f-minute decisions)"))
        # "200k" reads better than 2e5 with an offset text in the corner.
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))
    for k in range(len(panels), nrows * ncols):
        fig.delaxes(grid[k // ncols][k % ncols])
    handles = [
        Line2D(
            [], [], color=colours[label], lw=2.5, label=f"{label} ({len(group)} seed{'s' * (len(group) > 1)})"
        )
        for label, group in logs.items()
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 4), frameon=False)
    most = max(len(group) for group in logs.values())
    if most > 1:
        note = "line: mean over seeds, band: " + ("±1 std" if band == "std" else "min to max")
    else:
        note = "one seed per method: no band"
    presets = [log.preset for group in logs.values() for log in group if log.preset]
    set_title(fig, title or "Learning curves", presets, note)
    return fig


def plot_checkpoint_curves(
    curves: Mapping[str, Mapping[str, SeedCurve]], title: str, preset: str | None = None
) -> Figure:
    """Checkpoints of several methods' trainings, each played on one fixed evaluation: mean and
    band over seeds against training minutes, reward, total profit and FS side by side (the
    reproduction's Fig. 7, after the seed's).

    Drawn in matplotlib's defaults, not :data:`~sb3_wsis.plotting.common.STYLE`, as every
    reproduction report so far has drawn it (one look for reports that are compared).

    :param curves: method to its curves over seeds, keyed as :data:`CHECKPOINT_PANELS`; a
        missing key is not drawn.
    :param title: the figure's title.
    :param preset: the config preset the trainings ran on.
    """
    fig = new_figure(12, 4)
    axes = fig.subplots(1, 3)
    colours = controller_colours(curves)
    for ax, (key, label) in zip(axes, CHECKPOINT_PANELS, strict=True):
        for method, by_key in curves.items():
            curve = by_key.get(key)
            if curve is None or curve.steps.size == 0:
                continue
            colour = colours[method]
            ax.plot(curve.steps, curve.mean, color=colour, label=f"{method} ({curve.n_seeds} seeds)")
            ax.fill_between(curve.steps, curve.low, curve.high, color=colour, alpha=0.2)
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}k" if x else "0"))
        ax.set_xlabel("training minutes (lower-level iterations)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    set_title(fig, title, preset)
    return fig
