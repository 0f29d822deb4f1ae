"""Pure NumPy physics of the wind storage integrated system (seed section 2).

No reinforcement learning here: the environments, the baselines and the metrics all compose
these functions, so there is one source of physics.
"""

from sb3_wsis.physics.battery import Battery, Projection
from sb3_wsis.physics.degradation import degradation_coefficient, degradation_cost, lifetime_throughput
from sb3_wsis.physics.farm import Farm, FarmState
from sb3_wsis.physics.grid import fluctuations, violation_penalty, violation_penalty_array
from sb3_wsis.physics.turbine import (
    TurbineModel,
    clip_induction,
    disk_power,
    effective_induction,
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
)

__all__ = [
    "Battery",
    "Farm",
    "FarmState",
    "Projection",
    "TurbineModel",
    "WakeTable",
    "clip_induction",
    "combine_deficits",
    "degradation_coefficient",
    "degradation_cost",
    "disk_power",
    "effective_induction",
    "fluctuations",
    "lifetime_throughput",
    "overlap_fraction",
    "pair_geometry",
    "power_coefficient",
    "rated_induction",
    "turbine_power",
    "violation_penalty",
    "violation_penalty_array",
    "wake_coefficients",
]
