"""Battery dynamics (Eq. 7), limits (Eqs. 8-9), the safety projection and degradation (Eqs. 10-13)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_wsis.physics import Battery, degradation_coefficient, degradation_cost, lifetime_throughput
from sb3_wsis.system.config import preset
from sb3_wsis.system.plant import k_deg

BAT = Battery(
    e_min=0.6, e_max=5.4, p_charge_max=3.0, p_discharge_max=3.0, eta_charge=0.98, eta_discharge=0.98
)
DT = 1 / 60


def test_seed_k_deg_is_752_4_dollars_per_mwh() -> None:
    # C_R = $900, L_T = 1344 kWh = 1.344 MWh, RE = 0.89 (Table 1): 0.7524 $/kWh = 752.4 $/MWh.
    assert k_deg(preset("seed")) == pytest.approx(752.4, abs=0.05)
    assert degradation_coefficient(900.0, 1.344, 0.89) == pytest.approx(900 / (1.344 * 0.89))
    # The unit trap: a $/kWh figure would be a thousand times smaller.
    assert k_deg(preset("seed")) > 100.0


def test_degradation_cost_only_on_discharge() -> None:
    assert degradation_cost(752.4, 3.0, DT) == 0.0
    # Discharging 3 MW for one minute = 0.05 MWh -> $37.62.
    assert degradation_cost(752.4, -3.0, DT) == pytest.approx(37.62)


def test_table_method_eq10_11() -> None:
    # L_T,n = E * g_n * f_n averaged: 6 MWh * (0.8 * 6000 + 0.5 * 12000) / 2 = 32,400 MWh.
    assert lifetime_throughput(6.0, [0.8, 0.5], [6000, 12000]) == pytest.approx(32400.0)
    cfg = preset("seed").replace(
        **{"degradation.method": "table", "degradation.dod": [0.8, 0.5], "degradation.cycles": [6000, 12000]}
    )
    assert k_deg(cfg) == pytest.approx(900.0 / (32400.0 * 0.89))
    assert k_deg(preset("seed").replace(**{"degradation.enabled": False})) == 0.0


def test_dynamics_eq7_with_efficiencies() -> None:
    assert BAT.next_energy(3.0, 3.0) == pytest.approx(3.0 + 0.98 * 3.0 * DT)
    assert BAT.next_energy(3.0, -3.0) == pytest.approx(3.0 - 3.0 / 0.98 * DT)


def test_projection_respects_energy_window_not_only_power() -> None:
    # Nearly full: 3 MW for a minute would overfill; the projection stops exactly at E_max.
    e = 5.39
    p, violation = BAT.project(e, 3.0)
    assert p == pytest.approx(0.01 / (0.98 * DT))
    assert violation == pytest.approx(3.0 - p)
    assert BAT.next_energy(e, p) == pytest.approx(5.4)
    # Nearly empty on the other side.
    p, _ = BAT.project(0.61, -3.0)
    assert BAT.next_energy(0.61, p) == pytest.approx(0.6)
    # Power limits bind in the middle of the window.
    assert BAT.project(3.0, 7.0) == (3.0, 4.0)
    assert BAT.project(3.0, -7.0) == (-3.0, 4.0)


energies = st.floats(0.6, 5.4)
requests = st.floats(-20.0, 20.0)


@settings(max_examples=300, deadline=None)
@given(e=energies, p=requests)
def test_projection_idempotent_and_inside(e: float, p: float) -> None:
    applied, violation = BAT.project(e, p)
    low, high = BAT.bounds(e)
    assert low <= applied <= high
    assert low <= 0.0 <= high
    assert BAT.project(e, applied) == (applied, 0.0)
    assert violation == pytest.approx(abs(p - applied))


@settings(max_examples=100, deadline=None)
@given(e0=energies, seq=st.lists(requests, min_size=1, max_size=200))
def test_window_and_energy_balance_over_any_sequence(e0: float, seq: list[float]) -> None:
    e = e0
    charged = discharged = 0.0
    for p in seq:
        applied, _ = BAT.project(e, p)
        e = BAT.next_energy(e, applied)
        assert BAT.e_min <= e <= BAT.e_max
        charged += max(applied, 0.0) * DT
        discharged += max(-applied, 0.0) * DT
    # What went in minus losses equals the change of stored energy.
    assert e - e0 == pytest.approx(0.98 * charged - discharged / 0.98, abs=1e-9)
