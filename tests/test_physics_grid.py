"""The grid connection: power to the grid (Eq. 17), its fluctuation (Eq. 18), the violation
penalty (Eqs. 23-24), and the plant that composes them."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_wsis.data.days import WindDay
from sb3_wsis.physics.grid import fluctuation, fluctuations, grid_power, violation_penalty
from sb3_wsis.system.config import preset
from sb3_wsis.system.plant import Plant

POWER = st.floats(-50.0, 50.0, allow_nan=False)


def test_grid_power_and_fluctuation_by_hand() -> None:
    # Eq. (17): 12.5 MW from the farm, 2 MW into the battery -> 10.5 MW to the grid;
    # discharging 1.5 MW -> 14 MW.
    assert grid_power(12.5, 2.0) == 10.5
    assert grid_power(12.5, -1.5) == 14.0
    # Eq. (18): from 14 MW to 10.5 MW is a 3.5 MW change, whichever way it goes.
    assert fluctuation(10.5, 14.0) == 3.5
    assert fluctuation(14.0, 10.5) == 3.5


@settings(max_examples=200, deadline=None)
@given(st.lists(POWER, min_size=1, max_size=30), POWER)
def test_the_series_fluctuations_are_the_minutes_ones(p_grid: list[float], initial: float) -> None:
    prev = [initial, *p_grid[:-1]]
    each = [fluctuation(p, q) for p, q in zip(p_grid, prev, strict=True)]
    np.testing.assert_array_equal(fluctuations(p_grid, initial), each)


def test_the_plant_records_eqs_17_18_and_23_24() -> None:
    cfg = preset("seed").replace(**{"episode.minutes": 30})
    rng = np.random.default_rng(0)
    series = WindDay("random", None, rng.uniform(6, 14, 30), np.full(30, 270.0), np.full(30, 300.0), "test")
    plant = Plant(cfg)
    plant.reset(series)
    prev = plant.p_grid_prev
    for request in rng.uniform(-4, 4, 30):
        rec = plant.step(float(request))
        assert rec["P_G"] == grid_power(rec["P_W"], rec["P_B"])
        assert rec["P_FG"] == fluctuation(rec["P_G"], prev)
        assert rec["P_VG"] == violation_penalty(rec["P_FG"], cfg.grid.ramp_limit, cfg.grid.nu)
        prev = rec["P_G"]
    assert plant.p_grid_prev == pytest.approx(prev)
