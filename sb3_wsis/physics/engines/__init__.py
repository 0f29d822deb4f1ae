"""Farm engines the plant can run on, besides our own Jensen :class:`~sb3_wsis.physics.farm.Farm`.

An engine is anything with the part of :class:`~sb3_wsis.physics.farm.Farm`'s interface the
plant uses (:class:`FarmEngine`): ``n``, ``turbine``, ``wake_direction`` and ``evaluate``,
vectorised over a block of minutes with the inductions held. Engines that pay a fixed cost per
call (an external wake library) are :class:`MemoEngine`: they also carry a :class:`BlockMemo`,
which the plant uses to evaluate ahead and to reuse blocks whose inputs repeat, and take the
ambient turbulence intensity of each minute.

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


class MemoEngine(FarmEngine, Protocol):
    """An engine with a fixed cost per call: a :class:`BlockMemo` and a turbulence input."""

    memo: BlockMemo

    def evaluate(
        self, speed: ArrayLike, direction: ArrayLike, alpha: ArrayLike, ti: ArrayLike | None = None
    ) -> FarmState:
        """As :meth:`FarmEngine.evaluate`, with the ambient turbulence intensity of each minute
        (default the engine's own)."""
        ...


class BlockMemo:
    """Blocks of farm states already computed, keyed by episode inputs and held inductions.

    A block is the farm state of minutes ``start .. start + T - 1`` of one episode's series at
    one held induction vector. An engine whose calls cost a fixed overhead (milliseconds) is
    asked for many minutes at once, and a later minute of the same series at the same
    inductions (the wake-aware upper level returns to the same inductions whenever the
    direction returns to a bin; a test day is replayed) is read from the memo instead of
    computed again. Least recently used keys go first.

    How many minutes a miss evaluates (:meth:`span`): a long block costs more than a short one
    (on PyWake 240 minutes about 1.2 times 6, docs/benchmarks.md), which is wasted on
    inductions that change at the next decision, as a learned upper level's do. So inductions
    new to the series get the plant's first block (its decision period and the next
    decision's minute), and only inductions the series has held before (held past their first
    block, or back again) get ``lookahead`` minutes.

    :param lookahead: minutes evaluated on a miss of inductions the series has held before.
    :param max_blocks: blocks kept.
    :param adaptive: ``False``: every miss evaluates ``lookahead`` minutes (the memo before the
        adaptive span; kept to measure against).
    """

    def __init__(self, lookahead: int = 240, max_blocks: int = 512, adaptive: bool = True) -> None:
        self.lookahead = int(lookahead)
        self.max_blocks = int(max_blocks)
        self.adaptive = adaptive
        self._blocks: OrderedDict[tuple[bytes, bytes], list[tuple[int, FarmState, list[float]]]] = (
            OrderedDict()
        )
        self._count = 0
        self.hits = 0
        self.misses = 0

    @staticmethod
    def series_key(
        speed: NDArray[np.float64], direction: NDArray[np.float64], ti: NDArray[np.float64] | None = None
    ) -> bytes:
        """The identity of an episode's inputs: a digest of their bytes (microseconds a day).

        :param speed: the free-stream speeds.
        :param direction: the directions.
        :param ti: the turbulence intensity of each minute, when the engine reads the day's own.
        """
        digest = hashlib.blake2b(np.ascontiguousarray(speed, dtype=np.float64).tobytes(), digest_size=16)
        digest.update(np.ascontiguousarray(direction, dtype=np.float64).tobytes())
        if ti is not None:
            digest.update(b"ti")
            digest.update(np.ascontiguousarray(ti, dtype=np.float64).tobytes())
        return digest.digest()

    def span(self, series: bytes, alpha: NDArray[np.float64], first: int) -> int:
        """Minutes to evaluate on a miss of ``alpha`` in ``series`` (see the class).

        :param first: the length of a first block (the plant's: ``f + 1`` minutes).
        """
        if self.adaptive and (series, alpha.tobytes()) not in self._blocks:
            return min(first, self.lookahead)
        return self.lookahead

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
