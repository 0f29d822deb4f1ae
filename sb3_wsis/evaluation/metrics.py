"""Metrics of a played episode, computed from its per-minute record alone.

Everything here reads only the columns of the record (the ``info`` names of the environments),
so the same numbers can be recomputed by anyone from a run folder's ``records.csv``. Profit and
penalty are :mod:`sb3_wsis.physics.rewards`'s, the formulas of the rewards the agents learn from.

- total profit, Eq. (14): revenue ``sum Pr P_G dt`` minus degradation ``sum C_deg``;
- penalty: ``sum beta1 P_VG + beta2 G_L`` (the lower reward's penalty terms, Eqs. 28-29);
- objective: revenue minus degradation minus penalty, the lower level's objective (Eq. 22 with
  Eq. 29's safety term), i.e. the sum of the unscaled lower rewards of Eq. (28) as the seed writes
  it (``reward.lower_revenue: grid``): what the oracle maximises;
- FS, Eq. (41): ``sum P_FG``; VO, Eq. (42): minutes with ``P_FG > P_FG,max + 1e-6`` (the
  tolerance keeps a plan that sits exactly on the threshold from counting);
- largest one-minute ramp; minutes whose rolling window (``grid.window_minutes``) has a
  max-minus-min of P_G above ``grid.window_limit``;
- battery use: charge and discharge throughput (MWh), equivalent full cycles (discharged energy
  over nameplate capacity), state-of-charge range and minutes at a limit of the energy window.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from sb3_wsis.physics.battery import DT_HOURS
from sb3_wsis.physics.grid import VO_TOLERANCE
from sb3_wsis.physics.rewards import lower_penalty, profit
from sb3_wsis.system.config import WSISConfig
from sb3_wsis.system.plant import PER_TURBINE_KEYS

#: Metrics where a smaller value is better (for relative comparisons and reports).
LOWER_IS_BETTER = frozenset(
    {"degradation_cost", "penalty", "FS", "VO", "max_ramp", "window_violations", "discharge_mwh", "cycles"}
)


def records_frame(records: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """Per-minute records as a table: one column per scalar, ``<key>_<i>`` per turbine.

    :param records: the ``info`` records of an episode, in order.
    """
    rows = []
    for rec in records:
        row: dict[str, Any] = {}
        for key, value in rec.items():
            if key == "records":
                continue
            if key in PER_TURBINE_KEYS:
                for i, v in enumerate(np.asarray(value, dtype=np.float64)):
                    row[f"{key}_{i}"] = float(v)
            else:
                row[key] = value
        rows.append(row)
    return pd.DataFrame(rows)


def rolling_range(values: np.ndarray, window: int) -> np.ndarray:
    """Max minus min of ``values`` over each trailing window of ``window`` samples.

    :param values: a series.
    :param window: window length in samples; shorter at the start.
    """
    s = pd.Series(values)
    return (s.rolling(window, min_periods=1).max() - s.rolling(window, min_periods=1).min()).to_numpy()


def episode_metrics(
    frame: pd.DataFrame, config: WSISConfig, decision_seconds: Sequence[float] | None = None
) -> dict[str, float]:
    """Metrics of one episode from its record table (see the module docstring).

    :param frame: :func:`records_frame` of the episode.
    :param config: the config it was played with (thresholds, weights, capacity).
    :param decision_seconds: wall-clock time of each controller decision, if measured.
    :return: metric name to value.
    """
    dt = DT_HOURS
    g, r, b = config.grid, config.reward, config.battery
    p_fg = frame["P_FG"].to_numpy(dtype=np.float64)
    p_b = frame["P_B"].to_numpy(dtype=np.float64)
    e_b = frame["E_B"].to_numpy(dtype=np.float64)
    revenue = float(frame["revenue"].sum())
    degradation = float(frame["C_deg"].sum())
    penalty = float(lower_penalty(frame["P_VG"].sum(), frame["G_L"].sum(), r.beta1, r.beta2))
    window = rolling_range(frame["P_G"].to_numpy(dtype=np.float64), g.window_minutes)
    at_limit = (np.abs(e_b - b.e_min) <= 1e-6) | (np.abs(e_b - b.e_max) <= 1e-6)
    out = {
        "minutes": len(frame),
        "energy_mwh": float(frame["P_W"].sum() * dt),
        "grid_energy_mwh": float(frame["P_G"].sum() * dt),
        "total_profit": profit(revenue, degradation),
        "revenue": revenue,
        "degradation_cost": degradation,
        "penalty": penalty,
        "objective": profit(revenue, degradation) - penalty,
        "FS": float(p_fg.sum()),
        "VO": int(np.count_nonzero(p_fg > g.ramp_limit + VO_TOLERANCE)),
        "max_ramp": float(p_fg.max()) if len(p_fg) else 0.0,
        "window_violations": int(np.count_nonzero(window > g.window_limit + VO_TOLERANCE)),
        "charge_mwh": float(np.maximum(p_b, 0.0).sum() * dt),
        "discharge_mwh": float(np.maximum(-p_b, 0.0).sum() * dt),
        "cycles": float(np.maximum(-p_b, 0.0).sum() * dt / b.capacity),
        "soc_min": float(frame["soc"].min()),
        "soc_max": float(frame["soc"].max()),
        "minutes_at_soc_limit": int(np.count_nonzero(at_limit)),
    }
    if decision_seconds is not None and len(decision_seconds):
        ms = np.asarray(decision_seconds, dtype=np.float64) * 1e3
        out["decision_ms_median"] = float(np.median(ms))
        out["decision_ms_max"] = float(ms.max())
    return out


def mean_metrics(per_day: Mapping[str, Mapping[str, float]]) -> dict[str, float]:
    """Mean of each metric over days.

    :param per_day: day name to its metrics.
    """
    keys = next(iter(per_day.values())).keys() if per_day else []
    return {k: float(np.mean([m[k] for m in per_day.values() if k in m])) for k in keys}


def relative(metrics: Mapping[str, float], base: Mapping[str, float]) -> dict[str, float]:
    """Each metric over the same metric of a base controller (as the seed reports against MPC).

    Metrics whose base is 0 are left out (a ratio would be meaningless).

    :param metrics: a controller's metrics.
    :param base: the base controller's metrics on the same day(s).
    """
    return {k: float(v / base[k]) for k, v in metrics.items() if k in base and base[k] not in (0, 0.0)}
