"""Figures of the per-minute records: one day's powers and battery, and the days' wind.

- :func:`plot_day`: wind speed, farm and grid power with the allowed ramp band, the one-minute
  ramp against its threshold, battery power and state of charge, over a day or a window of it
  (the seed's Fig. 8 shows 100 minutes of a low- and a high-wind day);
- :func:`plot_wind_profiles`: the free-stream wind speed of each day over 24 h, one panel per
  day (the seed's Fig. 4).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MultipleLocator

from sb3_wsis.physics.battery import DT_HOURS
from sb3_wsis.physics.grid import VO_TOLERANCE
from sb3_wsis.plotting.common import PlotError, new_figure, set_title, styled
from sb3_wsis.system.config import GridConfig

#: Length of a day (minutes): the wind panels always span 24 h.
MINUTES_PER_DAY = 1440
#: The fluctuation threshold P_FG,max (MW/min) used when the run's config is not known: the
#: system config's default (the seed's 3 MW/min).
DEFAULT_RAMP_LIMIT = GridConfig().ramp_limit
#: Length of the seed's Fig. 8 windows (minutes).
FIG8_MINUTES = 100
#: Windows at least this long are drawn against hours of the day; shorter ones against minutes.
HOURS_AXIS_MINUTES = 360
#: Columns :func:`plot_day` reads.
DAY_COLUMNS = ("day", "minute", "wind_speed", "P_W", "P_G", "P_B", "soc")
#: Width of the moving mean drawn over the one-minute wind (minutes).
WIND_MEAN_MINUTES = 10

COLOURS = {
    "wind": "#1f77b4",
    "P_W": "#2ca02c",
    "P_G": "#1f1f1f",
    "band": "#9ecae1",
    "limit": "#d62728",
    "charge": "#2ca02c",
    "discharge": "#d62728",
    "soc": "#9467bd",
}


def _require_columns(records: pd.DataFrame, columns: Sequence[str]) -> None:
    missing = [c for c in columns if c not in records.columns]
    if missing:
        raise PlotError(f"the records lack the column(s) {', '.join(missing)}; a records.csv has them all")


def record_days(records: pd.DataFrame) -> list[str]:
    """Day names of a records table, in order of first appearance."""
    _require_columns(records, ("day",))
    return list(dict.fromkeys(records["day"].astype(str)))


def day_frame(records: pd.DataFrame, day: str) -> pd.DataFrame:
    """The rows of one day, sorted by minute.

    :raises PlotError: if ``day`` is not in the records (the message lists the days).
    """
    days = record_days(records)
    if str(day) not in days:
        raise PlotError(f"day {day!r} is not in the records; the days are {', '.join(days)}")
    frame = records[records["day"].astype(str) == str(day)]
    return frame.sort_values("minute").reset_index(drop=True)


def window_bounds(frame: pd.DataFrame, start: int | None, minutes: int | None) -> tuple[int, int]:
    """First and last minute (inclusive) of the requested window of one day's rows.

    :param frame: one day's rows (:func:`day_frame`).
    :param start: first minute of the day (default the day's first).
    :param minutes: length in minutes (default up to the day's end); cut at the day's end.
    :raises PlotError: on a negative start, a length below 1, or a start after the day's end.
    """
    first, last = int(frame["minute"].min()), int(frame["minute"].max())
    if start is not None and start < 0:
        raise PlotError(f"start must be a minute of the day, 0 or more; got {start}")
    if minutes is not None and minutes < 1:
        raise PlotError(f"minutes must be 1 or more; got {minutes}")
    lo = first if start is None else int(start)
    if lo > last:
        raise PlotError(f"start {lo} is after the day's last minute {last}; use a start of {first}..{last}")
    hi = last if minutes is None else min(last, lo + int(minutes) - 1)
    return lo, hi


def _time_axis(minute: np.ndarray, lo: int, hi: int) -> tuple[np.ndarray, str, bool]:
    """The x values, their label and whether they are hours (long windows) or minutes."""
    if hi - lo + 1 >= HOURS_AXIS_MINUTES:
        return minute / 60.0, "time of day (h)", True
    return minute.astype(np.float64), "minute of the day (min)", False


def _legend_right(ax: Axes) -> None:
    # Outside the axes, so a legend never covers a curve; constrained layout makes room for it.
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, frameon=False)


def busiest_window(p_fg: np.ndarray, ramp_limit: float, minutes: int = FIG8_MINUTES) -> tuple[int, int]:
    """The window of a day with the most minutes above the ramp limit, as the seed's Fig. 8
    shows one: its first minute and its length.

    :param p_fg: the day's one-minute ramps ``P_FG`` (MW/min), from its first minute.
    :param ramp_limit: ``P_FG,max`` (MW/min); a minute counts when ``P_FG`` exceeds it by more
        than :data:`~sb3_wsis.physics.grid.VO_TOLERANCE`, as VO counts it.
    :param minutes: the window's length, cut to the day's.
    :return: ``(start, length)``, the earliest such window on a tie.
    """
    over = (np.asarray(p_fg) > ramp_limit + VO_TOLERANCE).astype(float)
    window = min(minutes, len(over))
    counts = np.convolve(over, np.ones(window), mode="valid")
    return int(np.argmax(counts)), window


@styled
def plot_day(
    records: pd.DataFrame,
    day: str,
    start: int | None = None,
    minutes: int | None = None,
    ramp_limit: float | None = None,
    soc_limits: tuple[float, float] | None = None,
    controller: str | None = None,
    preset: str | None = None,
) -> Figure:
    """Wind, powers, ramp and battery of one day or a window of it (seed Fig. 8).

    Five panels sharing the time axis:

    1. free-stream wind speed (m/s);
    2. farm power ``P_W`` and grid power ``P_G`` (MW), with the band ``P_G(t-1) +- P_FG,max``
       that ``P_G(t)`` must stay in;
    3. the one-minute ramp ``P_FG = |P_G(t) - P_G(t-1)|`` (MW/min) against ``P_FG,max``, the
       farm's own ramp ``|P_W(t) - P_W(t-1)|`` for comparison and the violations marked;
    4. battery power ``P_B`` (MW, positive charges);
    5. state of charge (%), with the energy window when known.

    :param records: a ``records.csv`` table (several days are fine).
    :param day: the day's name.
    :param start: first minute of the window (default the day's start).
    :param minutes: window length in minutes (default to the day's end).
    :param ramp_limit: ``P_FG,max`` (MW/min); default :data:`DEFAULT_RAMP_LIMIT`.
    :param soc_limits: the energy window as state-of-charge fractions, drawn dashed.
    :param controller: the controller's name, for the title.
    :param preset: the config preset's name, for the subtitle.
    :raises PlotError: on a day not in the records, a bad window or missing columns.
    """
    _require_columns(records, DAY_COLUMNS)
    limit = DEFAULT_RAMP_LIMIT if ramp_limit is None else float(ramp_limit)
    frame = day_frame(records, day)
    lo, hi = window_bounds(frame, start, minutes)
    p_g_all = frame["P_G"].to_numpy(np.float64)
    # The previous minute comes from the whole day, so the window's first band and ramps are
    # the real ones even when the window starts mid-day.
    prev_g = np.concatenate([[np.nan], p_g_all[:-1]])
    p_w_all = frame["P_W"].to_numpy(np.float64)
    ramp_w = np.abs(np.diff(p_w_all, prepend=np.nan))
    ramp_g = frame["P_FG"].to_numpy(np.float64) if "P_FG" in frame.columns else np.abs(p_g_all - prev_g)
    keep = ((frame["minute"] >= lo) & (frame["minute"] <= hi)).to_numpy()
    window = frame[keep]
    x, xlabel, hours = _time_axis(window["minute"].to_numpy(), lo, hi)
    violation = ramp_g[keep] > limit + VO_TOLERANCE

    fig = new_figure(10.0, 11.0)
    axes = fig.subplots(5, 1, sharex=True, height_ratios=[1.0, 1.4, 1.1, 1.1, 0.9])
    ax_wind, ax_power, ax_ramp, ax_batt, ax_soc = axes

    ax_wind.plot(x, window["wind_speed"], color=COLOURS["wind"], lw=1.0, label="free-stream")
    ax_wind.set_ylabel("wind speed (m/s)")
    ax_wind.set_title("Wind speed")
    _legend_right(ax_wind)

    band_lo, band_hi = prev_g[keep] - limit, prev_g[keep] + limit
    # Below zero the band only describes power the plant cannot send: cut it at the lowest
    # power drawn, so a calm day's axis is spent on its curves.
    floor = min(0.0, float(np.nanmin(window[["P_W", "P_G"]].to_numpy())))
    band_lo = np.maximum(band_lo, floor)
    ax_power.fill_between(
        x,
        band_lo,
        band_hi,
        step="mid",
        color=COLOURS["band"],
        alpha=0.45,
        lw=0,
        label=f"allowed: $P_G(t-1) \\pm$ {limit:g} MW",
    )
    ax_power.plot(x, window["P_W"], color=COLOURS["P_W"], lw=1.0, label="$P_W$ farm")
    ax_power.plot(x, window["P_G"], color=COLOURS["P_G"], lw=1.2, label="$P_G$ to grid")
    ax_power.set_ylabel("power (MW)")
    ax_power.set_title("Farm and grid power")
    _legend_right(ax_power)

    fs, vo = float(np.nansum(ramp_g[keep])), int(np.count_nonzero(violation))
    ax_ramp.plot(x, ramp_w[keep], color=COLOURS["P_W"], lw=0.8, alpha=0.6, label="$|\\Delta P_W|$ farm")
    ax_ramp.plot(x, ramp_g[keep], color=COLOURS["P_G"], lw=1.1, label="$P_{FG}=|\\Delta P_G|$ grid")
    ax_ramp.axhline(
        limit, color=COLOURS["limit"], ls="--", lw=1.2, label=f"$P_{{FG,max}}$ = {limit:g} MW/min"
    )
    if vo:
        ax_ramp.plot(
            x[violation],
            ramp_g[keep][violation],
            "o",
            ms=3.5,
            color=COLOURS["limit"],
            label=f"violation ({vo})",
        )
    ax_ramp.set_ylabel("ramp (MW/min)")
    ax_ramp.set_title(f"One-minute ramp of grid power: FS = {fs:.2f} MW, VO = {vo}")
    ax_ramp.set_ylim(bottom=0.0)
    _legend_right(ax_ramp)

    p_b = window["P_B"].to_numpy(np.float64)
    # Charge and discharge are filled separately from 0: a ``where=`` mask would drop every
    # isolated minute, and a smoothing battery mostly acts in isolated minutes.
    for part, key in ((np.maximum(p_b, 0.0), "charge"), (np.minimum(p_b, 0.0), "discharge")):
        ax_batt.fill_between(x, 0.0, part, step="mid", color=COLOURS[key], alpha=0.75, lw=0, label=key)
    if "P_B_request" in window.columns:
        request = window["P_B_request"].to_numpy(np.float64)
        # Only worth a line when the safety rule actually changed a request.
        if np.nanmax(np.abs(request - p_b), initial=0.0) > 1e-6:
            ax_batt.step(x, request, where="mid", color="0.3", lw=0.8, ls=":", label="requested")
    ax_batt.axhline(0.0, color="0.4", lw=0.6)
    ax_batt.set_ylabel("$P_B$ (MW, + charges)")
    charged = float(np.maximum(p_b, 0).sum() * DT_HOURS)
    discharged = float(np.maximum(-p_b, 0).sum() * DT_HOURS)
    if np.any(np.abs(p_b) > 1e-9):
        ax_batt.set_title(f"Battery power: {charged:.2f} MWh charged, {discharged:.2f} MWh discharged")
    else:
        ax_batt.set_title("Battery power: idle")
        ax_batt.set_ylim(-1.0, 1.0)
    _legend_right(ax_batt)

    ax_soc.plot(x, 100.0 * window["soc"], color=COLOURS["soc"], lw=1.2, label="state of charge")
    if soc_limits is not None:
        for k, bound in enumerate(soc_limits):
            ax_soc.axhline(
                100.0 * bound, color="0.4", ls="--", lw=0.8, label="energy window" if k == 0 else None
            )
    ax_soc.set_ylabel("state of charge (%)")
    ax_soc.set_title("Battery state of charge")
    ax_soc.set_ylim(0.0, 100.0)
    ax_soc.set_xlabel(xlabel)
    _legend_right(ax_soc)

    if hours:
        ax_soc.set_xlim(lo / 60.0, (hi + 1) / 60.0)
        ax_soc.xaxis.set_major_locator(MultipleLocator(3 if hi - lo > 12 * 60 else 1))
    else:
        ax_soc.set_xlim(lo - 0.5, hi + 0.5)
    whole = (lo, hi) == (int(frame["minute"].min()), int(frame["minute"].max()))
    span = "whole day" if whole else f"minutes {lo}-{hi}"
    who = f"{controller}: " if controller else ""
    set_title(fig, f"{who}day {day}, {span}", preset)
    return fig


@styled
def plot_wind_profiles(
    records: pd.DataFrame, days: Sequence[str] | None = None, preset: str | None = None
) -> Figure:
    """Free-stream wind speed of each day over 24 h, one panel per day (seed Fig. 4).

    The one-minute speed is drawn thin, its :data:`WIND_MEAN_MINUTES`-minute moving mean on top;
    panels share the speed axis so days compare at a glance.

    :param records: a ``records.csv`` table.
    :param days: the days to draw, in order (default every day of the records).
    :param preset: the config preset's name, for the subtitle.
    :raises PlotError: on a day not in the records or missing columns.
    """
    _require_columns(records, ("day", "minute", "wind_speed"))
    names = list(days) if days is not None else record_days(records)
    frames = [day_frame(records, d) for d in names]
    if not frames:
        raise PlotError("the records hold no day to draw")
    ncols = 1 if len(frames) == 1 else 2
    nrows = math.ceil(len(frames) / ncols)
    fig = new_figure(5.2 * ncols, 2.6 * nrows + 0.9)
    grid = fig.subplots(nrows, ncols, sharex=True, sharey=True, squeeze=False)
    for k, (name, frame) in enumerate(zip(names, frames, strict=True)):
        ax = grid[k // ncols][k % ncols]
        hours = frame["minute"].to_numpy(np.float64) / 60.0
        speed = frame["wind_speed"].to_numpy(np.float64)
        mean = pd.Series(speed).rolling(WIND_MEAN_MINUTES, center=True, min_periods=1).mean()
        ax.plot(hours, speed, color=COLOURS["wind"], lw=0.5, alpha=0.45, label="1-min")
        ax.plot(hours, mean, color=COLOURS["wind"], lw=1.3, label=f"{WIND_MEAN_MINUTES}-min mean")
        ax.set_title(f"{name}: mean {np.nanmean(speed):.1f} m/s, max {np.nanmax(speed):.1f} m/s")
        ax.set_xlim(0.0, MINUTES_PER_DAY / 60.0)
        ax.xaxis.set_major_locator(MultipleLocator(4))
        if k % ncols == 0:
            ax.set_ylabel("wind speed (m/s)")
        if k >= len(frames) - ncols:
            ax.set_xlabel("time of day (h)")
            ax.xaxis.set_tick_params(labelbottom=True)
    for k in range(len(frames), nrows * ncols):
        # An odd number of days leaves one cell empty.
        fig.delaxes(grid[k // ncols][k % ncols])
    # Set once, after every day is drawn: with shared axes an early limit would clip later days.
    top = max(float(np.nanmax(f["wind_speed"])) for f in frames)
    grid[0][0].set_ylim(0.0, 1.05 * top if top > 0 else 1.0)
    handles, labels = grid[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), frameon=False)
    set_title(fig, "Free-stream wind speed" + (", one panel per day" if len(frames) > 1 else ""), preset)
    return fig
