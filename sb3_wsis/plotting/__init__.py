"""Figures of evaluation runs and training logs (the seed's section 4, Figs. 4 to 8).

Every ``plot_*`` function returns a :class:`matplotlib.figure.Figure` and never shows it;
:func:`save_figure` writes one atomically, :func:`plot_command` is ``wsis plot``.

- :func:`plot_wind_profiles`: the days' free-stream wind over 24 h (Fig. 4);
- :func:`plot_relative_bars`: metrics of several controllers relative to a baseline, per day
  and on average (Figs. 5 and 6); :func:`mean_over_seeds` makes one input of a method's seeds;
- :func:`plot_learning_curves`: mean over seeds with a shaded band against timesteps (Fig. 7);
  :func:`plot_checkpoint_curves`: the same for a reproduction's checkpoint curves;
- :func:`plot_day`: wind, farm and grid power with the ramp band, ramp, battery power and state
  of charge over a day or a window of it (Fig. 8); :func:`busiest_window` finds the window with
  the most ramp violations.

The figures of ``wsis reproduce``'s report are these, chosen and written by
:mod:`sb3_wsis.reproduce.figures`.
"""

from sb3_wsis.plotting.command import PLOT_KINDS, discover, plot_command
from sb3_wsis.plotting.common import FIGURE_FORMATS, PlotError, controller_colours, save_figure
from sb3_wsis.plotting.day import busiest_window, plot_day, plot_wind_profiles
from sb3_wsis.plotting.learning import (
    BANDS,
    CHECKPOINT_PANELS,
    SeedCurve,
    aggregate_seeds,
    plot_checkpoint_curves,
    plot_learning_curves,
)
from sb3_wsis.plotting.loaders import (
    EvaluationRun,
    TrainingLog,
    load_evaluation_run,
    load_training_log,
    read_evaluations,
    read_metrics,
    read_progress,
    read_records,
)
from sb3_wsis.plotting.relative import (
    DEFAULT_RELATIVE_METRICS,
    mean_over_seeds,
    plot_relative_bars,
    relative_table,
)

__all__ = [
    "BANDS",
    "CHECKPOINT_PANELS",
    "DEFAULT_RELATIVE_METRICS",
    "FIGURE_FORMATS",
    "PLOT_KINDS",
    "EvaluationRun",
    "PlotError",
    "SeedCurve",
    "TrainingLog",
    "aggregate_seeds",
    "busiest_window",
    "controller_colours",
    "discover",
    "load_evaluation_run",
    "load_training_log",
    "mean_over_seeds",
    "plot_checkpoint_curves",
    "plot_command",
    "plot_day",
    "plot_learning_curves",
    "plot_relative_bars",
    "plot_wind_profiles",
    "read_evaluations",
    "read_metrics",
    "read_progress",
    "read_records",
    "relative_table",
    "save_figure",
]
