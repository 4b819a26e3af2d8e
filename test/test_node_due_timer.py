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


"""DueTimer on a real rclpy node: it fires once at the time it was set to, moves, cancels."""

import time

from finger_synth.nodes.due_timer import DueTimer
from finger_synth.nodes.runtime import fastest_executor
import pytest
from ros_test_support import spin_until

rclpy = pytest.importorskip('rclpy')
from rclpy.executors import SingleThreadedExecutor  # noqa: E402, I100

pytestmark = pytest.mark.ros

MS = 1_000_000


@pytest.fixture(params=['single_threaded', 'fastest'])
def timed(context, request):
    """Yield a node, its DueTimer, the calls, and an executor: the node's or single-threaded."""
    node = rclpy.create_node('due_timer_test', context=context)
    calls = []
    timer = DueTimer(node, lambda: calls.append(node.get_clock().now().nanoseconds))
    executor = (SingleThreadedExecutor(context=context) if request.param == 'single_threaded'
                else fastest_executor(context))
    executor.add_node(node)
    yield node, timer, calls, executor
    executor.shutdown()
    node.destroy_node()


def _now(node):
    return node.get_clock().now().nanoseconds


def test_it_fires_at_the_time_it_was_set_to_and_not_before(timed):
    node, timer, calls, executor = timed
    spin_until(executor, lambda: False, 0.2)
    assert calls == []  # created cancelled
    now = _now(node)
    timer.schedule(now + 300 * MS)
    assert timer.due_ns == now + 300 * MS
    spin_until(executor, lambda: False, 0.15)
    assert calls == []
    assert spin_until(executor, lambda: calls, 5.0)
    assert calls[0] >= now + 300 * MS
    assert timer.due_ns is None
    spin_until(executor, lambda: False, 0.4)
    assert len(calls) == 1  # once, until set again


def test_the_time_counts_from_the_schedule_call_not_from_an_earlier_reading(timed):
    node, timer, calls, executor = timed
    now = _now(node)
    time.sleep(0.3)  # the callback's own work between reading the clock and scheduling
    timer.schedule(now + 400 * MS)
    assert timer.due_ns == now + 400 * MS
    assert spin_until(executor, lambda: calls, 5.0)
    assert now + 400 * MS <= calls[0] < now + 600 * MS  # not 400 ms after the schedule call


def test_sooner_only_moves_it_earlier_never_later(timed):
    node, timer, calls, executor = timed
    now = _now(node)
    timer.schedule(now + 400 * MS)
    timer.schedule(now + 5_000 * MS, sooner_only=True)
    timer.schedule(None, sooner_only=True)
    assert timer.due_ns == now + 400 * MS
    timer.schedule(now + 100 * MS, sooner_only=True)
    assert timer.due_ns == now + 100 * MS
    started = time.monotonic()
    assert spin_until(executor, lambda: calls, 5.0)
    assert time.monotonic() - started < 0.4 - 0.05  # the earlier time, not the 400 ms one


def test_a_passed_time_fires_after_a_millisecond_and_none_cancels(timed):
    node, timer, calls, executor = timed
    now = _now(node)
    timer.schedule(now - 50 * MS)
    assert now + MS <= timer.due_ns <= _now(node) + MS
    assert spin_until(executor, lambda: calls, 5.0)
    now = _now(node)
    timer.schedule(now + 100 * MS)
    timer.schedule(None)
    assert timer.due_ns is None
    spin_until(executor, lambda: False, 0.4)
    assert len(calls) == 1
