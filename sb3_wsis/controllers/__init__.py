"""Controllers behind one interface: non-learned baselines and adapters for learned policies."""

from sb3_wsis.controllers.base import BaseController, EpisodeContext, GreedyUpper, IdleLower, Level, Team
from sb3_wsis.controllers.forecast import (
    NoisyForecast,
    PerfectForecast,
    PersistenceForecast,
    planned_farm_power,
)
from sb3_wsis.controllers.learned import PolicyController, policy_controller
from sb3_wsis.controllers.lp import BatteryLP, LPPlan, Terminal
from sb3_wsis.controllers.mpc import MPCLower
from sb3_wsis.controllers.oracle import OracleLower
from sb3_wsis.controllers.registry import CONTROLLERS, controller_names, describe_controllers, make_team
from sb3_wsis.controllers.smoothing import LowPassLower, MovingAverageLower, RampLimiterLower
from sb3_wsis.controllers.wake_steering import WakeSteeringUpper, optimal_inductions

__all__ = [
    "CONTROLLERS",
    "BaseController",
    "BatteryLP",
    "EpisodeContext",
    "GreedyUpper",
    "IdleLower",
    "LPPlan",
    "Level",
    "LowPassLower",
    "MPCLower",
    "MovingAverageLower",
    "NoisyForecast",
    "OracleLower",
    "PerfectForecast",
    "PersistenceForecast",
    "PolicyController",
    "RampLimiterLower",
    "Team",
    "Terminal",
    "WakeSteeringUpper",
    "controller_names",
    "describe_controllers",
    "make_team",
    "optimal_inductions",
    "planned_farm_power",
    "policy_controller",
]
