"""Stop training cleanly on Ctrl-C or SIGTERM.

Inside :class:`GracefulStop` the first SIGINT or SIGTERM only sets a flag; the training loop
checks it between steps, writes a final checkpoint and returns, so a stop never lands in the
middle of an update or a replay-buffer write. A second Ctrl-C raises ``KeyboardInterrupt`` at
once. Handlers are only installed in the main thread (Python's rule) and restored on exit.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType
from typing import Any


class GracefulStop:
    """Context manager whose :attr:`requested` turns true on the first SIGINT/SIGTERM."""

    def __init__(self) -> None:
        self.requested = False
        self.signal_name: str | None = None
        self._previous: dict[int, Any] = {}

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.requested and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.requested = True
        self.signal_name = signal.Signals(signum).name

    def __enter__(self) -> GracefulStop:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()
