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

"""The replay timing plan: rate, start offset, loop, /clock ticks and latched topics first."""

import math
import re

from finger_synth.bags.playback import check_settings, offered_qos, OfferedQos, PlaybackPlan
from finger_synth.bags.qos import make_qos
from finger_synth.bags.reader import BagMessage
import pytest

START = 5 * 10**9
PERIOD = 100_000_000  # 10 Hz


def _bag(n=10):
    messages = [BagMessage('/tf_static', 'tf2_msgs/msg/TFMessage', START, b's')]
    for i in range(n):
        messages.append(BagMessage('/tf', 'tf2_msgs/msg/TFMessage', START + i * PERIOD,
                                   bytes([i])))
    return messages


def _published(plan, limit=10_000):
    events = []
    for event in plan.events():
        events.append(event)
        if len(events) >= limit:
            break
    return events


def test_original_timing_and_rate_factor():
    for rate in (1.0, 2.5):
        events = [e for e in _published(PlaybackPlan(_bag(), rate=rate, clock=False))
                  if e.message is not None and e.message.topic == '/tf']
        assert [e.message.data for e in events] == [bytes([i]) for i in range(10)]
        walls = [e.wall_s for e in events]
        assert walls == pytest.approx([i * 0.1 / rate for i in range(10)])


def test_start_offset_skips_data_but_publishes_tf_static_first():
    events = _published(PlaybackPlan(_bag(), start_offset=0.45, clock=False))
    assert events[0].message.topic == '/tf_static' and events[0].wall_s == 0.0
    data = [e.message.data for e in events[1:]]
    assert data == [bytes([i]) for i in range(5, 10)]
    assert events[1].wall_s == pytest.approx(0.05)


def test_clock_ticks_carry_bag_time_and_precede_each_message():
    events = _published(PlaybackPlan(_bag(), clock_rate=40.0))
    ticks = [e for e in events if e.message is None]
    stamps = [e.bag_ns for e in ticks]
    assert stamps == sorted(stamps) and stamps[0] == START
    # At least 40 ticks per second of bag time (0.9 s of data plus one gap).
    assert len(ticks) >= 40
    for before, event in zip(events, events[1:]):
        if event.message is not None and event.message.topic == '/tf':
            assert before.message is None and before.bag_ns == event.message.log_time_ns
    walls = [e.wall_s for e in events]
    assert walls == sorted(walls)


def test_loop_repeats_timeline_with_one_gap_and_no_latched_repeat():
    plan = PlaybackPlan(_bag(), loop=True, clock=False)
    events = _published(plan, limit=1 + 3 * 10)
    assert [e.message.topic for e in events].count('/tf_static') == 1
    second = events[11:21]
    assert [e.loop_index for e in second] == [1] * 10
    assert [e.message.data for e in second] == [bytes([i]) for i in range(10)]
    assert second[0].wall_s == pytest.approx(1.0)
    assert plan.duration_s == pytest.approx(1.0)


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match='rate'):
        PlaybackPlan(_bag(), rate=0.0)
    with pytest.raises(ValueError, match='start_offset'):
        PlaybackPlan(_bag(), start_offset=-1.0)
    with pytest.raises(ValueError, match='sorted'):
        PlaybackPlan(list(reversed(_bag())))
    assert _published(PlaybackPlan([], loop=True)) == []


def test_offered_qos_follows_the_recorded_profile():
    assert offered_qos([]) == OfferedQos(reliable=True, transient_local=False, depth=100)
    assert offered_qos([make_qos(10, reliable=False)]) == OfferedQos(False, False, 100)
    latched = offered_qos([make_qos(1, transient_local=True)], latched_count=3)
    assert latched == OfferedQos(reliable=True, transient_local=True, depth=3)
    assert offered_qos([make_qos(1, transient_local=True)], latched_count=0).depth == 1


def test_latched_count_is_at_least_one():
    plan = PlaybackPlan(_bag(3) + [BagMessage('/tf_static', 'tf2_msgs/msg/TFMessage',
                                              START + 4 * PERIOD, b't')])
    assert plan.latched_count('/tf_static') == 2
    assert plan.latched_count('/tf') == 1


def test_settings_out_of_range_are_refused_naming_them():
    for name, value in (('rate', 0.0), ('rate', -1.0), ('rate', float('nan')),
                        ('start_offset', -0.5), ('clock_rate', -1.0), ('delay', -1.0),
                        ('wait_for_subscribers', -2.0), ('start_offset', math.inf),
                        ('clock_rate', math.inf), ('delay', math.inf), ('rate', math.inf),
                        ('wait_for_subscribers', math.inf)):
        with pytest.raises(ValueError, match=f'^{name} must be finite and >'):
            check_settings({name: value})
    check_settings({'rate': 0.5, 'start_offset': 0.0, 'clock_rate': 0.0, 'delay': 0.0,
                    'wait_for_subscribers': 0.0, 'bag': 'ignored'})


def test_a_start_offset_at_or_past_the_last_message_is_refused():
    end = START + 9 * PERIOD + 1  # as rosbags gives it: just after the last message
    for offset in (100.0, 0.9, 1e30):
        with pytest.raises(ValueError, match=re.escape(f'start_offset {offset:g} s is at or '
                                                       'past the end of the bag, which lasts '
                                                       '0.9 s')):
            check_settings({'start_offset': offset}, START, end)
    check_settings({'start_offset': 0.85}, START, end)
    check_settings({'start_offset': 0.0}, START, START + 1)  # a bag of one message


def test_the_offset_is_held_against_the_span_of_the_topics_played():
    # /tf stops at 0.3 s in a bag that runs on: an offset of 0.5 s would play nothing of it.
    bag = sorted([m for m in _bag() if m.topic != '/tf' or m.log_time_ns <= START + 3 * PERIOD]
                 + [BagMessage('/other', 'std_msgs/msg/Empty', START + i * PERIOD, b'')
                    for i in range(10)], key=lambda m: m.log_time_ns)
    with pytest.raises(ValueError, match='start_offset 0.5 s is at or past the end of the bag, '
                                         'which lasts 0.3 s'):
        PlaybackPlan([m for m in bag if m.topic == '/tf'], start_offset=0.5)
    assert PlaybackPlan(bag, start_offset=0.5).message_count > 0


def test_summary_says_whether_the_replay_stopped_before_its_end():
    plan = PlaybackPlan(_bag())
    assert plan.message_count == 11
    assert plan.summary(11) == 'done: 11 messages published'
    assert plan.summary(4) == 'stopped: 4 of 11 messages published'
    looping = PlaybackPlan(_bag(), loop=True)
    assert looping.summary(40) == 'stopped: 40 messages published (looping)'
    # Only latched messages: a looping replay ends after them.
    assert PlaybackPlan(_bag(0), loop=True).summary(1) == 'done: 1 messages published'
