"""``render()`` frames of the WSIS environments: what a minute of the system looks like.

Three panels, drawn with matplotlib's Agg backend into an RGB array (for videos,
``gymnasium.wrappers.RecordVideo``): the turbines' commanded and effective inductions along the
row, the battery's state of charge within its window, and the last hour of grid power with the
band the ramp limit allows around the previous minute.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.plant import MinuteRecord, Plant

#: Minutes of grid power drawn.
HISTORY = 60


class Rendered(Protocol):
    """What a frame reads of an environment (a :class:`~sb3_wsis.envs.base.WSISEnv` has it)."""

    @property
    def config(self) -> WSISConfig: ...

    @property
    def plant(self) -> Plant: ...


def render_frame(
    env: Rendered,
    record: MinuteRecord | None,
    history: Sequence[float],
    width: int = 720,
    height: int = 300,
) -> NDArray[np.uint8]:
    """One frame of ``env`` (a :class:`~sb3_wsis.envs.base.WSISEnv`) after ``record``'s minute.

    :param env: the environment (its config and plant are read).
    :param record: the last minute's record (``None`` right after a reset).
    :param history: the episode's grid power so far (MW), the last :data:`HISTORY` drawn.
    :param width: frame width in pixels.
    :param height: frame height in pixels.
    :return: an ``(height, width, 3)`` uint8 array.
    """
    # An Agg canvas of its own: no pyplot, so no global backend to switch for each frame.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    cfg = env.config
    fig = Figure(figsize=(width / 100, height / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax_farm, ax_soc, ax_grid = fig.subplots(1, 3, gridspec_kw={"width_ratios": [3, 1, 4]})
    n = cfg.n_turbines
    plant = env.plant
    commanded = np.asarray(record["alpha_command"] if record is not None else plant.alpha_command)
    effective = np.asarray(record["alpha"] if record is not None else np.full(n, np.nan))
    x = np.arange(n)
    ax_farm.bar(x - 0.2, commanded, 0.4, label="commanded", color="tab:blue")
    ax_farm.bar(x + 0.2, effective, 0.4, label="effective", color="tab:cyan")
    ax_farm.set_ylim(0, 0.5)
    ax_farm.set_xlabel("turbine (upstream first)")
    ax_farm.set_ylabel("axial induction a")
    title = "farm"
    if record is not None:
        title = f"U {record['wind_speed']:.1f} m/s, {record['wind_direction']:.0f} deg"
    ax_farm.set_title(title, fontsize=9)
    ax_farm.legend(fontsize=7, loc="upper right")
    b = cfg.battery
    soc = float(record["soc"]) if record is not None else float(plant.energy / b.capacity)
    ax_soc.bar([0], [soc], color="tab:green")
    # The allowed window [E_min, E_max] as fractions of the capacity.
    ax_soc.axhspan(b.e_min / b.capacity, b.e_max / b.capacity, color="0.9", zorder=0, label="window")
    ax_soc.legend(fontsize=7, loc="upper right")
    ax_soc.set_ylim(0, 1)
    ax_soc.set_xticks([])
    ax_soc.set_ylabel("state of charge")
    ax_soc.set_title(f"SOC {soc:.2f}", fontsize=9)
    ramp = cfg.grid.ramp_limit
    values = np.asarray(list(history)[-HISTORY:], dtype=np.float64)
    if values.size:
        t = np.arange(len(history) - values.size, len(history))  # minutes of the episode
        ax_grid.plot(t, values, color="tab:red", label="P_G")
        if values.size > 1:
            prev = values[:-1]
            ax_grid.fill_between(
                t[1:], prev - ramp, prev + ramp, color="tab:red", alpha=0.15, label="allowed band"
            )
    ax_grid.set_xlabel(f"minute of the episode (the last {HISTORY})")
    ax_grid.set_ylabel("grid power P_G (MW)")
    ax_grid.set_title(f"ramp limit {ramp:g} MW/min", fontsize=9)
    if values.size:
        ax_grid.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


__all__ = ["HISTORY", "render_frame"]
