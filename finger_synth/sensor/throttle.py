# Copyright 2026 The finger_synth Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Per-key log throttling, for the input faults of the sources and the synthesis node alike.

The first report of a kind goes out; repeats within a period are counted and summarised with
the next one that goes out, or by :meth:`LogThrottle.flush` once the period is over when no
next one comes (the end of a burst of bad input is not lost). It lives beside the sensor
model because both layers that meet sensor input (``sources`` and ``synthesis``) may import
``sensor`` and not each other.
"""

import threading
import time
from typing import Callable, Hashable

DROPPED = 'dropped'  # the key of dropped-input reports


class LogThrottle:
    """
    Decide which reports to log: one period for every key, thread-safe.

    Parameters
    ----------
    period
        minimum seconds between two reports of one key.
    warn
        callable taking one message string (e.g. a ROS logger's ``warning``); None counts
        without logging.
    clock
        monotonic clock in seconds (injectable for tests).

    Attributes
    ----------
    dropped
        inputs counted by :meth:`drop` so far.

    """

    def __init__(self, period: float = 2.0, warn: Callable[[str], None] | None = None,
                 clock: Callable[[], float] = time.monotonic):
        self.period = float(period)
        self.warn = warn
        self.clock = clock
        self.dropped = 0
        self._last: dict = {}
        self._suppressed: dict = {}
        self._latest: dict = {}  # key: the latest suppressed text (report) or reason (drop)
        self._lock = threading.Lock()

    def check(self, key: Hashable, now: float | None = None) -> int | None:
        """Return None (suppress) or how many were suppressed before this one (log it)."""
        return self._check(key, None, now)

    def _check(self, key: Hashable, text: str | None, now: float | None = None) -> int | None:
        """:meth:`check`, keeping ``text`` of a suppressed report for :meth:`flush`."""
        now = self.clock() if now is None else now
        with self._lock:
            last = self._last.get(key)
            if last is not None and now - last < self.period:
                # In the same lock as the count: flush (another thread) sees both or neither.
                self._suppressed[key] = self._suppressed.get(key, 0) + 1
                if text is not None:
                    self._latest[key] = text
                return None
            self._last[key] = now
            self._latest.pop(key, None)
            return self._suppressed.pop(key, 0)

    def report(self, key: Hashable, text: str) -> bool:
        """Log ``text`` unless a report of ``key`` went out within the period; True if logged."""
        return self._emit(key, text, self._check(key, text))

    def drop(self, reason: str) -> bool:
        """Count one dropped input and report it (throttled); True when this call logged."""
        with self._lock:
            self.dropped += 1
        return self._emit(DROPPED, reason, self._check(DROPPED, reason))

    def flush(self, now: float | None = None) -> int:
        """
        Log the reports held back for keys whose period is over; return how many were logged.

        For a timer of the node: a burst of bad input that then stops would otherwise never
        have its count, or its latest message, logged. Each summary restarts its key's period.
        """
        now = self.clock() if now is None else now
        with self._lock:
            # Keys held by a bare check() have no text to log: their count waits for the next.
            due = [key for key in self._latest
                   if now - self._last.get(key, now) >= self.period]
            held = [(key, self._suppressed.pop(key) - 1, self._latest.pop(key)) for key in due]
            for key in due:
                self._last[key] = now
        for key, earlier, text in held:
            self._emit(key, text, earlier)
        return len(held)

    def _emit(self, key: Hashable, text: str, earlier: int | None) -> bool:
        """Log ``text`` of ``key`` with the ``earlier`` reports it stands for (None: held)."""
        if earlier is None:
            return False
        if key == DROPPED:
            text = (f'dropped an input: {text}' if not earlier else
                    f'dropped {earlier + 1} inputs since the last report; latest: {text}')
        elif earlier:
            text += f' ({earlier} more like this since the last report)'
        if self.warn is not None:
            self.warn(text)
        return True
