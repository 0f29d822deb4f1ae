"""The seed paper's numbers (its section 4), which the report sets beside the reproduction's.

They come from the seed's own simulator (WFSim), wind and farm, so they are a reference for
the direction and size of each effect, not values to match.
"""

from __future__ import annotations

#: Section 4.2, Fig. 5: PAMA-DDPG relative to MPC ("+11 %, -19 % and -22 %").
SEED_COMPARISON = {"pama_ddpg": {"total_profit": 1.11, "FS": 0.81, "VO": 0.78}}
#: Section 4.2: MPC's own values, the base of those ratios ($/day, MW/day, minutes/day).
SEED_MPC_BASE = {"total_profit": 840.55, "FS": 19.01, "VO": 23}
#: Section 4.3, Fig. 6: PAMA-DDPG trained without the wake model or without the degradation
#: cost, relative to the complete one.
SEED_COMPLETENESS = {
    "no-wake": {"total_profit": 0.85, "FS": 1.07, "VO": 1.08},
    "no-degradation": {"total_profit": 0.91, "FS": 1.35, "VO": 1.52},
}
#: Section 4.4, Fig. 7: where each method converges on the fixed sequence (iterations) and its
#: reward, profit ($) and FS (MW) there.
SEED_CONVERGENCE = {
    "pama_ddpg": {"iterations": 40_000, "reward": 15.57, "profit": 8.18, "FS": 0.71},
    "ma_ddpg": {"iterations": 50_000, "reward": 14.69, "profit": 7.49, "FS": 0.96},
}
#: Section 4.6, Table 2: PAMA-DDPG's (total profit, FS, VO) for each degradation weight beta1.
SEED_TABLE2 = {
    0.0: (945.11, 34.96, 47),
    0.5: (936.18, 16.93, 19),
    1.0: (932.45, 14.28, 20),
    5.0: (933.01, 15.39, 18),
    10.0: (930.12, 14.11, 18),
}
#: Section 4.6, Table 3: the same for each charging and discharging efficiency eta.
SEED_TABLE3 = {0.95: (932.67, 15.27, 18), 0.98: (933.01, 15.39, 18), 1.00: (936.45, 16.36, 19)}

__all__ = [
    "SEED_COMPARISON",
    "SEED_COMPLETENESS",
    "SEED_CONVERGENCE",
    "SEED_MPC_BASE",
    "SEED_TABLE2",
    "SEED_TABLE3",
]
