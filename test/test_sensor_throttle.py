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

"""The one log throttle of the sources and the synthesis node."""

from finger_synth.sensor.throttle import LogThrottle


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_check_counts_what_it_suppresses_per_key():
    throttle = LogThrottle(period=1.0)
    assert throttle.check('a', 0.0) == 0
    assert throttle.check('a', 0.5) is None
    assert throttle.check('b', 0.5) == 0
    assert throttle.check('a', 0.9) is None
    assert throttle.check('a', 1.2) == 2


def test_report_logs_once_per_period_with_the_count_suppressed():
    clock, messages = FakeClock(), []
    throttle = LogThrottle(2.0, messages.append, clock)
    assert throttle.report('bad', 'first') and not throttle.report('bad', 'second')
    assert throttle.report('other', 'another kind')
    clock.now += 2.0
    assert throttle.report('bad', 'third')
    assert messages == ['first', 'another kind',
                        'third (1 more like this since the last report)']


def test_drop_counts_everything_and_reports_once_per_period():
    clock, messages = FakeClock(), []
    throttle = LogThrottle(5.0, messages.append, clock)
    assert throttle.drop('a') and not throttle.drop('b') and not throttle.drop('c')
    clock.now += 5.0
    assert throttle.drop('d')
    assert throttle.dropped == 4
    assert messages == ['dropped an input: a',
                        'dropped 3 inputs since the last report; latest: d']


def test_flush_logs_what_a_burst_held_back_once_its_period_is_over():
    clock, messages = FakeClock(), []
    throttle = LogThrottle(2.0, messages.append, clock)
    throttle.drop('first')
    throttle.drop('second')
    throttle.drop('third')
    throttle.report('nan', 'NaN in body 1')
    throttle.report('nan', 'NaN in body 2')
    throttle.report('quiet', 'once')
    clock.now += 1.0
    assert throttle.flush() == 0  # within the period: still held
    clock.now += 1.0
    assert throttle.flush() == 2
    assert messages[-2:] == ['dropped 2 inputs since the last report; latest: third',
                             'NaN in body 2']
    assert throttle.flush() == 0 and len(messages) == 5  # nothing held twice
    # The summary restarted the period: a drop right after it is held again.
    assert not throttle.drop('fourth')
    clock.now += 2.0
    assert throttle.flush() == 1 and messages[-1] == 'dropped an input: fourth'
    assert throttle.dropped == 4


def test_flush_leaves_a_count_held_by_a_bare_check_to_the_next_report():
    clock, messages = FakeClock(), []
    throttle = LogThrottle(1.0, messages.append, clock)
    assert throttle.check('a') == 0 and throttle.check('a') is None  # no text to flush
    throttle.report('b', 'first')
    throttle.report('b', 'second')
    clock.now += 1.0
    assert throttle.flush() == 1 and messages == ['first', 'second']
    assert throttle.check('a') == 1  # the held count comes with the next one that goes out
    assert not throttle.report('b', 'third')  # held: the flush restarted b's period
    clock.now += 1.0
    assert throttle.report('b', 'fourth') and throttle.flush() == 0  # third went with it
    assert messages == ['first', 'second', 'fourth (1 more like this since the last report)']
