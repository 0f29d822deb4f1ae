"""Subnormal numbers flushed to zero during training (sb3_wsis.policies.numerics)."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3 import DDPG

from sb3_wsis.policies import PINNDDPG
from sb3_wsis.policies.numerics import flush_denormals, flushing_denormals
from tests.test_pinn_ddpg import lower_env, trained

TINY = float(np.finfo(np.float32).tiny)  # the smallest normal float32, 2**-126


def subnormal_fraction(optimizer: th.optim.Optimizer) -> float:
    states = [s[k] for s in optimizer.state.values() for k in ("exp_avg", "exp_avg_sq")]
    total = sum(x.numel() for x in states)
    return sum(int(((x != 0) & (x.abs() < TINY)).sum()) for x in states) / total


def test_the_block_flushes_and_restores() -> None:
    assert not flushing_denormals()
    with flush_denormals():
        assert flushing_denormals()
        assert (th.tensor([TINY / 4]) * 1.0).item() == 0.0
        with flush_denormals():  # nested: the outer block's setting survives the inner one
            pass
        assert flushing_denormals()
    assert not flushing_denormals()
    assert (th.tensor([TINY / 4]) * 1.0).item() == pytest.approx(TINY / 4)
    with flush_denormals(enabled=False):
        assert not flushing_denormals()


def test_the_flag_is_restored_when_the_block_raises() -> None:
    with pytest.raises(RuntimeError), flush_denormals():
        raise RuntimeError("boom")
    assert not flushing_denormals()


def test_arithmetic_on_normal_numbers_is_untouched() -> None:
    # Hypothesis refuses to run while subnormals are flushed, so the random inputs come from a
    # seeded generator: magnitudes from 4 * 2**-126 to 2**100, both signs.
    rng = np.random.default_rng(0)
    x = th.from_numpy(
        (rng.choice([-1.0, 1.0], 10_000) * np.exp2(rng.uniform(-124.0, 100.0, 10_000))).astype(np.float32)
    )
    y = th.from_numpy(rng.uniform(0.5, 2.0, 10_000).astype(np.float32))
    outside = x * y + x / y
    with flush_denormals():
        inside = x * y + x / y
    assert th.equal(inside, outside)


@pytest.mark.parametrize("flush", [True, False])
def test_adam_state_of_dead_units_decays_to_zero_not_to_subnormals(flush: bool) -> None:
    """Subnormal Adam moments (what 800 updates of a dead ReLU unit leave) become zeros at the
    next update when flushing, and stay subnormal when not."""
    model = trained(PINNDDPG, steps=100, flush_denormals=flush)
    for optimizer in (model.actor.optimizer, model.critic.optimizer):
        for state in optimizer.state.values():
            state["exp_avg"].fill_(TINY / 8)
        assert subnormal_fraction(optimizer) > 0.4
    model.learn(2, reset_num_timesteps=False)
    for optimizer in (model.actor.optimizer, model.critic.optimizer):
        assert (subnormal_fraction(optimizer) == 0.0) is flush
    assert not flushing_denormals()  # training leaves the thread as it found it


def test_without_subnormals_flushing_changes_no_bit() -> None:
    """A short run never goes subnormal, so both settings train the same weights as stock DDPG
    (the long-run bit-for-bit identity needs ``flush_denormals=False``)."""
    stock = trained(DDPG)
    for flush in (True, False):
        ours = trained(PINNDDPG, flush_denormals=flush).policy.state_dict()
        assert all(th.equal(ours[k], v) for k, v in stock.policy.state_dict().items())


def test_saved_models_keep_the_setting(tmp_path) -> None:
    model = PINNDDPG("MlpPolicy", lower_env(), flush_denormals=False, policy_kwargs={"net_arch": [8]})
    model.save(tmp_path / "m.zip")
    assert PINNDDPG.load(tmp_path / "m.zip").flush_denormals is False
