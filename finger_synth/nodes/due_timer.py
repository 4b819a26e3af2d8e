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
DueTimer: an rclpy timer that fires when work is due, not at a fixed rate.

A node whose timer has work only now and then (a body going quiet, a lost body's fallback
frames) would otherwise wake at its highest rate all the time; each wake-up costs the executor
and the callback even when it finds nothing to do.
"""

from rclpy.node import Node

# A deadline just passed must not spin the executor.
MIN_PERIOD_NS = 1_000_000


class DueTimer:
    """
    A one-shot timer on ``node``'s clock: :meth:`schedule` sets it to a node-clock time.

    It calls ``callback()`` once at that time, then waits for the next :meth:`schedule` (which
    the callback may make).
    """

    def __init__(self, node: Node, callback):
        self._callback = callback
        self._clock = node.get_clock()
        self._timer = node.create_timer(1.0, self._on_timer)
        self._timer.cancel()
        self.due_ns = None  # node-clock ns of the next call, None while cancelled

    def _on_timer(self):
        self._timer.cancel()
        self.due_ns = None
        self._callback()

    def schedule(self, due_ns: int | None, sooner_only: bool = False):
        """
        Fire at node-clock ``due_ns`` (at least 1 ms from now); None cancels.

        With ``sooner_only`` the timer only ever moves earlier: a later ``due_ns``, or None,
        leaves it as it is. The period counts from the clock's reading here, where the timer
        restarts, not from the caller's earlier one: the work done since would delay it.
        """
        if due_ns is None:
            if not sooner_only:
                self._timer.cancel()
                self.due_ns = None
            return
        if sooner_only and self.due_ns is not None and self.due_ns <= due_ns:
            return
        now_ns = self._clock.now().nanoseconds
        period_ns = max(due_ns - now_ns, MIN_PERIOD_NS)
        self._timer.timer_period_ns = period_ns
        self._timer.reset()
        self.due_ns = now_ns + period_ns
