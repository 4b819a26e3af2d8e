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
Per-key log throttling.

The first report of a kind goes out; repeats within a period are counted and summarised with
the next one that goes out.
"""


class LogThrottle:
    """
    Decide which reports to log; one period (seconds) for every key, on a caller's clock.

    ``check(key, now)`` returns None to stay quiet, or the number of reports of that key that
    were suppressed since the last one logged (0 for a first report).
    """

    def __init__(self, period: float = 2.0):
        self.period = float(period)
        self._last: dict = {}
        self._suppressed: dict = {}

    def check(self, key, now: float) -> int | None:
        """Return None (suppress) or how many were suppressed before this one (log it)."""
        last = self._last.get(key)
        if last is not None and now - last < self.period:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return None
        self._last[key] = now
        return self._suppressed.pop(key, 0)
