"""The autopilot's STATUSTEXTs relayed to the operator, at a bounded rate.

A flight controller can say a great deal in a burst (a failing sensor, a pre-arm
check each second). ``StatusTextRelay`` passes the texts on in order, at most
``per_s`` a second; the rest wait, up to ``AUTOPILOT_TEXTS_WAITING``, beyond which
the oldest are dropped and the next text relayed says how many were.

Pure bookkeeping on the agent's monotonic clock; the agent turns each text into an
AUTOPILOT_TEXT event.
"""

import math
from collections import deque

AUTOPILOT_TEXTS_WAITING = 50
"""The autopilot's texts waiting to be relayed, at most."""


class StatusTextRelay:
    """A one-second window of at most ``per_s`` texts, and the texts waiting."""

    def __init__(self, per_s: int) -> None:
        self._per_s = per_s
        self._window_s = -math.inf
        self._in_window = 0
        self._dropped = 0
        self._waiting: deque[str] = deque(maxlen=AUTOPILOT_TEXTS_WAITING)

    def relay(self, new_texts: list[str], now_s: float) -> list[str]:
        """Take ``new_texts``; return those to relay now, oldest first.

        Args:
            new_texts: what the autopilot said since the last call.
            now_s: the agent's monotonic clock [s].
        """
        for text in new_texts:
            if len(self._waiting) == self._waiting.maxlen:
                self._dropped += 1
            self._waiting.append(text)
        if now_s - self._window_s >= 1.0:
            self._window_s = now_s
            self._in_window = 0
        out: list[str] = []
        while self._waiting and self._in_window < self._per_s:
            text = self._waiting.popleft()
            self._in_window += 1
            if self._dropped:
                text = f"{text} ({self._dropped} earlier texts not relayed)"
                self._dropped = 0
            out.append(text)
        return out
