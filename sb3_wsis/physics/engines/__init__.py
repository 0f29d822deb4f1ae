"""Farm engines the plant can run on, besides our own Jensen :class:`~sb3_wsis.physics.farm.Farm`.

An engine is anything with the part of :class:`~sb3_wsis.physics.farm.Farm`'s interface the
plant uses (:class:`FarmEngine`): ``n``, ``turbine``, ``wake_direction`` and ``evaluate``,
vectorised over a block of minutes with the inductions held. Engines that pay a fixed cost per
call (an external wake library) also carry a :class:`BlockMemo`, which the plant uses to
evaluate ahead and to reuse blocks whose inputs repeat.

Like the rest of :mod:`sb3_wsis.physics`, nothing here imports the rest of the package; an
engine's own library is imported only when the engine is built.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sb3_wsis.physics.farm import FarmState
from sb3_wsis.physics.turbine import TurbineModel


class FarmEngine(Protocol):
    """What the plant needs of a farm: the Jensen :class:`~sb3_wsis.physics.farm.Farm` or an engine."""

    n: int
    turbine: TurbineModel

    def evaluate(self, speed: ArrayLike, direction: ArrayLike, alpha: ArrayLike) -> FarmState:
        """Steady-state farm for each minute of a block; see :meth:`Farm.evaluate`."""
        ...

    def wake_direction(self, direction: ArrayLike) -> NDArray[np.float64]:
        """The directions (deg) the wakes are evaluated at; see :meth:`Farm.wake_direction`."""
        ...


class BlockMemo:
    """Blocks of farm states already computed, keyed by episode inputs and held inductions.

    A block is the farm state of minutes ``start .. start + T - 1`` of one episode's series at
    one held induction vector. An engine whose calls cost a fixed overhead (milliseconds,
    whatever the block's length) is asked for ``lookahead`` minutes at once, and a later minute
    of the same series at the same inductions (the wake-aware upper level returns to the same
    inductions whenever the direction returns to a bin; a training day is replayed) is read
    from the memo instead of computed again. Least recently used keys go first.

    :param lookahead: minutes evaluated per call on a miss.
    :param max_blocks: blocks kept.
    """

    def __init__(self, lookahead: int = 240, max_blocks: int = 512) -> None:
        self.lookahead = int(lookahead)
        self.max_blocks = int(max_blocks)
        self._blocks: OrderedDict[tuple[bytes, bytes], list[tuple[int, FarmState, list[float]]]] = (
            OrderedDict()
        )
        self._count = 0
        self.hits = 0
        self.misses = 0

    @staticmethod
    def series_key(speed: NDArray[np.float64], direction: NDArray[np.float64]) -> bytes:
        """The identity of an episode's inputs: a digest of their bytes (microseconds a day)."""
        digest = hashlib.blake2b(np.ascontiguousarray(speed, dtype=np.float64).tobytes(), digest_size=16)
        digest.update(np.ascontiguousarray(direction, dtype=np.float64).tobytes())
        return digest.digest()

    def get(
        self, series: bytes, alpha: NDArray[np.float64], t: int
    ) -> tuple[int, FarmState, list[float]] | None:
        """The block of ``series`` at ``alpha`` that holds minute ``t``, or ``None``."""
        key = (series, alpha.tobytes())
        entries = self._blocks.get(key)
        if entries is not None:
            for entry in entries:
                start, _, pw = entry
                if start <= t < start + len(pw):
                    self._blocks.move_to_end(key)
                    self.hits += 1
                    return entry
        self.misses += 1
        return None

    def put(
        self, series: bytes, alpha: NDArray[np.float64], start: int, block: FarmState
    ) -> tuple[int, FarmState, list[float]]:
        """Keep ``block`` (minutes from ``start``) and return it as :meth:`get` would."""
        key = (series, alpha.tobytes())
        entry = (start, block, block.total.tolist())
        self._blocks.setdefault(key, []).append(entry)
        self._blocks.move_to_end(key)
        self._count += 1
        while self._count > self.max_blocks:
            _, dropped = self._blocks.popitem(last=False)
            self._count -= len(dropped)
        return entry

    def clear(self) -> None:
        """Forget every block."""
        self._blocks.clear()
        self._count = 0
