"""Pure NumPy physics of the wind storage integrated system (seed section 2).

No reinforcement learning here: the environments, the baselines and the metrics all compose
these functions, so there is one source of physics. The rewards (:mod:`sb3_wsis.physics.rewards`)
are the problem's objective and penalty terms per minute, equations of the seed like the rest.
"""

from sb3_wsis.physics.battery import Battery, Projection
from sb3_wsis.physics.degradation import (
    degradation_coefficient,
    degradation_cost,
    degradation_cost_array,
    lifetime_throughput,
)
from sb3_wsis.physics.farm import Farm, FarmState
from sb3_wsis.physics.grid import (
    fluctuation,
    fluctuations,
    grid_power,
    grid_power_array,
    violation_penalty,
    violation_penalty_array,
)
from sb3_wsis.physics.rewards import (
    LowerRevenue,
    battery_limit_penalty,
    farm_revenue,
    induction_penalty,
    lower_penalty,
    lower_reward,
    profit,
    revenue,
    revenue_array,
    upper_reward,
)
from sb3_wsis.physics.turbine import (
    TurbineModel,
    clip_induction,
    disk_power,
    effective_induction,
    nominal_power,
    power_coefficient,
    rated_induction,
    turbine_power,
)
from sb3_wsis.physics.wake import (
    WakeTable,
    combine_deficits,
    overlap_fraction,
    pair_geometry,
    wake_coefficients,
    wake_deficit,
    waked_speed,
)

__all__ = [
    "Battery",
    "Farm",
    "FarmState",
    "LowerRevenue",
    "Projection",
    "TurbineModel",
    "WakeTable",
    "battery_limit_penalty",
    "clip_induction",
    "combine_deficits",
    "degradation_coefficient",
    "degradation_cost",
    "degradation_cost_array",
    "disk_power",
    "effective_induction",
    "farm_revenue",
    "fluctuation",
    "fluctuations",
    "grid_power",
    "grid_power_array",
    "induction_penalty",
    "lifetime_throughput",
    "lower_penalty",
    "lower_reward",
    "nominal_power",
    "overlap_fraction",
    "pair_geometry",
    "power_coefficient",
    "profit",
    "rated_induction",
    "revenue",
    "revenue_array",
    "turbine_power",
    "upper_reward",
    "violation_penalty",
    "violation_penalty_array",
    "wake_coefficients",
    "wake_deficit",
    "waked_speed",
]
