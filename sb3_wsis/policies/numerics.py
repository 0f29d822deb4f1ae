"""CPU floating-point settings for training: subnormal numbers flushed to zero.

Adam keeps a running mean of each weight's gradient, ``m <- beta1 m + (1 - beta1) g``. A ReLU
unit that stops firing gets zero gradients for good, so its ``m`` decays by ``beta1 = 0.9`` per
update and, after about 800 updates, falls below float32's smallest normal number (1.2e-38).
x86 processors then compute on it in microcode: measured on this project's machines, one fused
Adam step over 243,000 parameters (the seed's 400-300-400 critic) takes 0.30 ms on normal numbers
and 6.2 ms when its state is subnormal, and stock SB3 DDPG on the lower environment holds 20-30 %
of its Adam state subnormal after 1,000 steps (``docs/benchmarks.md``). Flushing subnormals to
zero (the FTZ/DAZ flags, :func:`torch.set_flush_denormal`) gives them the speed of zeros. It
changes only numbers below 1.2e-38, which Adam's update turns into steps below 1e-30, under
half the last bit of any weight above about 1e-23: the weights round to what they would have
been (7 trainings of 40,000 minutes gave the same results with and without, docs/benchmarks.md).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch as th

# The smallest subnormal float32, made from its bits: a conversion from a Python float would
# itself be flushed to zero if the flag were on when this module is imported.
_SUBNORMAL = th.tensor([1], dtype=th.int32).view(th.float32)


def flushing_denormals() -> bool:
    """Whether this thread flushes subnormal float32 numbers to zero now.

    torch has no getter for the flag, so this probes it: a product with a subnormal operand is
    zero exactly when the inputs are treated as zero (DAZ). It runs at every update, so the
    operand is made once.
    """
    return bool((_SUBNORMAL * 1.0).item() == 0.0)


@contextmanager
def flush_denormals(enabled: bool = True) -> Iterator[None]:
    """Flush subnormal numbers to zero inside the block, then restore the previous setting.

    The flag belongs to the calling thread: torch's intra-op worker threads keep theirs, so the
    gain is whole with ``torch.set_num_threads(1)`` (the project's training setting).

    :param enabled: ``False`` leaves the setting as it is (the block is then a no-op).
    """
    if not enabled or flushing_denormals():
        yield
        return
    if not th.set_flush_denormal(True):
        # A processor without FTZ/DAZ: nothing to gain, nothing to restore.
        yield
        return
    try:
        yield
    finally:
        th.set_flush_denormal(False)


__all__ = ["flush_denormals", "flushing_denormals"]
