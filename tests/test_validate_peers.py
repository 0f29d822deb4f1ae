"""Our Jensen farm against PyWake's NOJ over random layouts, inductions and directions.

Runs only where the ``validate`` extra is installed (``pip install -e .[validate]``); see
docs/physics.md for the recorded run. PyWake with ``NOJDeficit(k, ct2a=ct2a_mom1d)`` and a
constant thrust table ``Ct = 4a(1 - a)`` per turbine reproduces the formula exactly
(reference/wake-validation.md), so the tolerance is 1e-6 m/s.
"""

from __future__ import annotations

import numpy as np
import pytest

py_wake = pytest.importorskip("py_wake")

from py_wake.deficit_models.noj import NOJDeficit  # noqa: E402
from py_wake.deficit_models.utils import ct2a_mom1d  # noqa: E402
from py_wake.rotor_avg_models import AreaOverlapAvgModel, RotorCenter  # noqa: E402
from py_wake.site import UniformSite  # noqa: E402
from py_wake.superposition_models import LinearSum, MaxSum, SquaredSum  # noqa: E402
from py_wake.wind_farm_models import PropagateDownwind  # noqa: E402
from py_wake.wind_turbines import WindTurbines  # noqa: E402
from py_wake.wind_turbines.power_ct_functions import PowerCtTabular  # noqa: E402

from sb3_wsis.physics import Farm, TurbineModel  # noqa: E402

pytestmark = pytest.mark.validate

DISK = TurbineModel(diameter=100.0, air_density=1.2, power_scale=1.0, yaw=0.0, cut_in=0.0, cut_out=100.0)
SUPERPOSITION = {"rss": SquaredSum, "linear": LinearSum, "max": MaxSum}
ROTOR_AVG = {"hub": RotorCenter, "area": AreaOverlapAvgModel}


def pywake_speeds(x, y, alpha, speed, direction, combination, overlap):  # type: ignore[no-untyped-def]
    ws = np.arange(0.0, 31.0, 0.5)
    curves = [
        PowerCtTabular(ws, np.full_like(ws, 1e3), "w", np.full_like(ws, 4 * a * (1 - a))) for a in alpha
    ]
    n = len(x)
    turbines = WindTurbines(
        names=[f"t{i}" for i in range(n)],
        diameters=[100.0] * n,
        hub_heights=[80.0] * n,
        powerCtFunctions=curves,
    )
    deficit = NOJDeficit(k=0.08, ct2a=ct2a_mom1d, rotorAvgModel=ROTOR_AVG[overlap]())
    model = PropagateDownwind(UniformSite(p_wd=[1], ti=0.1), turbines, deficit, SUPERPOSITION[combination]())
    sim = model(x, y, type=list(range(n)), wd=[direction], ws=[speed])
    return sim.WS_eff.values.reshape(n)


def random_farm(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
    """Two staggered columns roughly along the wind, so most turbines sit in one or more wakes."""
    n = int(rng.integers(3, 9))
    direction = float(rng.integers(0, 360))  # on our 1-degree bins
    theta = np.radians(direction)
    down = np.array([-np.sin(theta), -np.cos(theta)])
    cross = np.array([down[1], -down[0]])
    along = np.arange(n) * rng.uniform(300, 700) + rng.uniform(-50, 50, n)
    lateral = (np.arange(n) % 2) * rng.uniform(0, 250) + rng.uniform(-60, 60, n)
    pts = along[:, None] * down + lateral[:, None] * cross
    return pts[:, 0], pts[:, 1], direction


@pytest.mark.parametrize("combination", ["rss", "linear", "max"])
@pytest.mark.parametrize("overlap", ["hub", "area"])
def test_random_farms_match_pywake(combination: str, overlap: str) -> None:
    rng = np.random.default_rng(2026)
    worst, waked = 0.0, 0
    for _ in range(20):
        x, y, direction = random_farm(rng)
        alpha = rng.uniform(0.02, 0.45, len(x))
        speed = float(rng.uniform(4, 20))
        ours = Farm.build(x, y, DISK, combination=combination, overlap=overlap).evaluate(
            [speed], direction, alpha
        )
        theirs = pywake_speeds(x, y, alpha, speed, direction, combination, overlap)
        worst = max(worst, float(np.abs(ours.speed[0] - theirs).max()))
        waked += int(np.count_nonzero(ours.speed[0] < speed - 1e-9))
    assert waked > 50  # the comparison exercises wakes, not free streams
    assert worst < 1e-6
