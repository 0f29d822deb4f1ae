"""Perfect-foresight oracle: one LP over the whole episode with the true wind.

At :meth:`OracleLower.reset` the oracle computes the farm power of every minute exactly as the
plant will produce it under the paired upper level
(:func:`~sb3_wsis.controllers.forecast.planned_farm_power`), solves the battery schedule of the
whole episode once (:class:`~sb3_wsis.controllers.lp.BatteryLP`, Eq. 22 with Eqs. 7-9 and
23-24) and then replays it minute by minute. Its objective is the optimum of the lower level's
problem **given that upper level**: no lower controller paired with the same upper can beat it,
causal or not (a controller with another upper level plays another farm power series, so it is
bounded by the oracle of its own upper level).

Terminal rule, ``free`` by default. The metric every controller is compared on is the episode
objective (revenue - degradation - penalty), which gives energy left in the battery no value.
With the reference's ``E_T >= E_0`` the oracle would have to buy back every MWh it used for
smoothing (about ``Pr / eta`` $/MWh) while a controller that simply ends the day emptier does
not, and the "bound" could lose to it (``tests/test_mpc_oracle.py`` constructs such a day). The
free oracle is the optimum of exactly the problem the metric scores, so it is the bound;
``terminal="at-least"`` keeps the reference's no-borrowing variant for energy-neutral
comparisons.

``vo_weight > 0`` is the exact-violation variant (``oracle-vo``): a binary per minute marks
``P_FG > R`` and costs ``vo_weight`` $ in the program (a MILP, :func:`scipy.optimize.milp`), so
with a large weight it finds the fewest violations the battery can achieve, then the best
objective among those schedules. Its episode objective is at most the plain oracle's.
"""

from __future__ import annotations

import warnings
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from sb3_wsis.controllers.base import BaseController, EpisodeContext, Level
from sb3_wsis.controllers.forecast import MEASUREMENT_TOL, FarmPlan, planned_farm_power
from sb3_wsis.controllers.lp import BatteryLP, LPPlan, Terminal
from sb3_wsis.controllers.wake_steering import WakeSteeringUpper
from sb3_wsis.errors import ConfigError
from sb3_wsis.system.spaces import ObservationScales

OracleTerminal = Literal["free", "at-least"]


class OracleLower(BaseController):
    """Replays the whole-episode optimal battery schedule (see the module docstring).

    :param upper: the upper level the plant will follow (default
        :class:`~sb3_wsis.controllers.wake_steering.WakeSteeringUpper`); pair the oracle with
        the same upper in the team.
    :param terminal: ``free`` (default, the bound of the episode objective) or ``at-least``
        (``E_T >= E_0``).
    :param vo_weight: cost ($) per minute above the threshold; > 0 solves the exact
        violation count as a MILP.
    """

    level: Level = "lower"
    name: str = "oracle"

    def __init__(
        self,
        upper: BaseController | None = None,
        terminal: OracleTerminal = "free",
        vo_weight: float = 0.0,
    ) -> None:
        super().__init__()
        if upper is not None and upper.level != "upper":
            raise ConfigError(f"oracle upper model: must be an upper-level controller, got {upper!r}")
        if terminal not in ("free", "at-least"):
            raise ConfigError(f"oracle terminal: must be 'free' or 'at-least', got {terminal!r}")
        if not vo_weight >= 0:
            raise ConfigError(f"oracle vo_weight: must be >= 0 $ per violation, got {vo_weight!r}")
        self.upper = upper
        self.terminal: OracleTerminal = terminal
        self.vo_weight = float(vo_weight)
        #: The episode's farm power and the schedule (after :meth:`reset`).
        self.farm_plan: FarmPlan | None = None
        self.plan: LPPlan | None = None

    def reset(self, context: EpisodeContext) -> None:
        super().reset(context)
        config = context.config
        lp = BatteryLP.from_config(config)
        self.farm_plan = planned_farm_power(config, context.series, self.upper or WakeSteeringUpper())
        p_wind = self.farm_plan.p_wind
        e0 = config.battery.e_initial
        terminal = Terminal("at-least", e0) if self.terminal == "at-least" else Terminal("free")
        self.plan = lp.solve(
            p_wind,
            context.series.prices(config.grid.price),
            e0,
            self.farm_plan.p_grid_initial,
            terminal,
            self.vo_weight,
        )
        self._scales = ObservationScales.from_config(config)
        self._warned = False
        self.t = 0

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float64]:
        """The planned power of this minute (float64, so the plan is applied exactly)."""
        plan = self.plan
        assert plan is not None and self.scaling is not None, "call reset() first"
        t = self.t
        if t >= len(plan):
            raise RuntimeError(f"the oracle planned {len(plan)} minutes: call reset()")
        p_wind = float(self._scales.decode_lower(obs).p_wind)
        if not self._warned and abs(p_wind - plan.p_wind[t]) > MEASUREMENT_TOL * self._scales.power:
            self._warned = True
            warnings.warn(
                f"oracle: the observed farm power {p_wind:.4f} MW at minute {t} differs from the "
                f"planned {plan.p_wind[t]:.4f} MW; is the team's upper level the one it planned for?",
                stacklevel=2,
            )
        self.t = t + 1
        return np.array([self.scaling.battery_action(float(plan.p_battery[t]))], dtype=np.float64)


__all__ = ["OracleLower"]
