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
Timing of a bag replay, without any middleware: what to publish, and when.

The replay node (:mod:`finger_synth.nodes.replay`) only sleeps and publishes; every decision
lives here so that it can be tested without DDS:

- messages keep their recorded spacing, divided by ``rate``;
- ``start_offset`` skips the first seconds of the bag, except for latched topics
  (``/tf_static``), whose messages are all published first, before anything else, because a
  late joiner would otherwise never get the static transforms;
- ``/clock`` ticks carry the bag time at ``clock_rate`` Hz of bag time and just before every
  message, so that nodes with ``use_sim_time`` see the stamps of the data they receive;
- ``loop`` replays the timeline again and again; latched topics are not repeated (their
  publishers keep the last messages for late joiners anyway).
"""

from dataclasses import dataclass
import itertools
import math

LATCHED_TOPICS = ('/tf_static',)

# Replay setting -> (accepts, what it must be). NaN fails every comparison, so it is refused;
# infinity too (an endless wait, /clock ticks 0 ns apart, an offset no integer holds).
LIMITS = {
    'rate': (lambda v: 0 < v < math.inf, 'finite and > 0'),
    'start_offset': (lambda v: 0 <= v < math.inf, 'finite and >= 0 s'),
    'clock_rate': (lambda v: 0 <= v < math.inf, 'finite and >= 0 Hz'),
    'delay': (lambda v: 0 <= v < math.inf, 'finite and >= 0 s'),
    'wait_for_subscribers': (lambda v: 0 <= v < math.inf, 'finite and >= 0 s'),
}


def check_settings(settings, bag_start_ns=None, bag_end_ns=None):
    """
    Raise ValueError naming the first replay setting out of range, before the bag is read.

    Parameters
    ----------
    settings
        ``{name: value}`` with any of the keys of :data:`LIMITS`.
    bag_start_ns, bag_end_ns
        the bag's first receive time and the time just after its last one (what
        :func:`finger_synth.bags.reader.bag_info` gives): a ``start_offset`` that reaches the
        last message is refused: it would play the latched topics and at most one message.

    """
    for name, (accepts, bound) in LIMITS.items():
        if name in settings and not accepts(settings[name]):
            raise ValueError(f'{name} must be {bound}, got {settings[name]:g}')
    offset = settings.get('start_offset', 0.0)
    if bag_end_ns is None or not offset > 0:
        return
    length_ns = bag_end_ns - 1 - bag_start_ns
    if offset * 1e9 >= length_ns - 0.5:  # in floats: 1e300 s must not overflow an int
        raise ValueError(f'start_offset {offset:g} s is at or past the end of the bag, '
                         f'which lasts {length_ns / 1e9:g} s')


@dataclass
class PlaybackEvent:
    """
    One thing to do at ``wall_s`` seconds after the start of playback.

    ``message`` is a :class:`finger_synth.bags.reader.BagMessage`, or None for a ``/clock``
    tick; ``bag_ns`` is the bag time (ns) that ``/clock`` should show at that moment.
    """

    wall_s: float
    bag_ns: int
    message: object
    loop_index: int = 0


class PlaybackPlan:
    """
    Plan the replay of ``messages`` (BagMessage list, in receive-time order).

    Parameters
    ----------
    messages
        every message of the bag (or of the selected topics), sorted by
        ``log_time_ns``.
    rate
        playback speed factor (> 0); 2.0 plays twice as fast.
    start_offset
        seconds of bag time to skip at the start (>= 0).
    loop
        repeat the timeline forever.
    clock_rate
        ``/clock`` ticks per second of bag time (0 disables the periodic ticks;
        ticks before each message stay unless ``clock=False``).
    clock
        publish ``/clock`` at all.
    latched_topics
        topics whose messages are published first, whatever the offset.

    Raises
    ------
    ValueError
        bad rate, offset or clock rate, or messages out of order.

    """

    def __init__(self, messages, rate=1.0, start_offset=0.0, loop=False, clock_rate=100.0,
                 clock=True, latched_topics=LATCHED_TOPICS):
        messages = list(messages)
        times = [m.log_time_ns for m in messages]
        if any(b < a for a, b in zip(times, times[1:])):
            raise ValueError('messages must be sorted by log_time_ns')
        # The offset counts from the first message given (of the selected topics), so it is
        # held against their span, which may be shorter than the bag's.
        check_settings({'rate': rate, 'start_offset': start_offset, 'clock_rate': clock_rate},
                       *((times[0], times[-1] + 1) if times else ()))
        self.rate = float(rate)
        self.loop = bool(loop)
        self.clock = bool(clock)
        self.clock_rate = float(clock_rate)
        latched = set(latched_topics)
        self.latched = [m for m in messages if m.topic in latched]
        timeline = [m for m in messages if m.topic not in latched]
        self.bag_start_ns = times[0] if times else 0
        self.start_ns = self.bag_start_ns + int(round(start_offset * 1e9))
        self.timeline = [m for m in timeline if m.log_time_ns >= self.start_ns]
        if self.timeline:
            gaps = [b.log_time_ns - a.log_time_ns
                    for a, b in zip(self.timeline, self.timeline[1:])
                    if b.log_time_ns > a.log_time_ns]
            # One typical gap between the end of a loop and the start of the next, so that
            # the last and first frames do not land at the same instant.
            gap = sorted(gaps)[len(gaps) // 2] if gaps else 0
            self.period_ns = self.timeline[-1].log_time_ns - self.start_ns + gap
        else:
            self.period_ns = 0

    @property
    def message_count(self):
        """Messages published by one pass, latched ones included."""
        return len(self.latched) + len(self.timeline)

    def summary(self, published):
        """Return the replay's last log line, saying whether it stopped before the end."""
        if self.loop and self.timeline:  # it ends only when stopped
            return f'stopped: {published} messages published (looping)'
        if published < self.message_count:
            return f'stopped: {published} of {self.message_count} messages published'
        return f'done: {published} messages published'

    def latched_count(self, topic):
        """Return how many latched messages ``topic`` has (at least 1: a publisher's depth)."""
        return max(1, sum(1 for m in self.latched if m.topic == topic))

    @property
    def duration_s(self):
        """Wall-clock seconds of one pass over the timeline."""
        return self.period_ns / 1e9 / self.rate

    def _one_pass(self, loop_index, wall_base):
        events = []
        for message in self.timeline:
            wall = wall_base + (message.log_time_ns - self.start_ns) / 1e9 / self.rate
            if self.clock:
                events.append(PlaybackEvent(wall, message.log_time_ns, None, loop_index))
            events.append(PlaybackEvent(wall, message.log_time_ns, message, loop_index))
        if self.clock and self.clock_rate > 0 and self.period_ns > 0:
            step_ns = 1e9 / self.clock_rate
            ticks = []
            for k in itertools.count():
                offset_ns = int(round(k * step_ns))
                if offset_ns >= self.period_ns:
                    break
                ticks.append(PlaybackEvent(wall_base + offset_ns / 1e9 / self.rate,
                                           self.start_ns + offset_ns, None, loop_index))
            # Stable merge: at equal times a message's own tick stays just before it.
            events = sorted(ticks + events, key=lambda e: (e.wall_s, e.message is not None))
        return events

    def events(self):
        """
        Yield :class:`PlaybackEvent` in wall-time order (forever when looping).

        Latched messages come first, at wall time 0 and with the bag time of the start.
        """
        for message in self.latched:
            yield PlaybackEvent(0.0, self.start_ns, message, 0)
        for loop_index in itertools.count():
            yield from self._one_pass(loop_index, loop_index * self.duration_s)
            if not self.loop or not self.timeline:
                return


@dataclass(frozen=True)
class OfferedQos:
    """What a replay publisher offers: reliability, durability and keep-last depth."""

    reliable: bool = True
    transient_local: bool = False
    depth: int = 100


def offered_qos(profiles, latched_count=1):
    """
    Return the QoS to offer for a topic, from the profiles recorded in the bag.

    Parameters
    ----------
    profiles
        rosbags ``Qos`` list of the topic (may be empty: reliable, volatile).
    latched_count
        how many messages a transient-local publisher must keep, so that a late joiner gets
        all of them.

    Returns
    -------
    OfferedQos
        The first recorded profile's reliability and durability; depth 100, or
        ``latched_count`` when transient-local.

    """
    if not profiles:
        return OfferedQos()
    first = profiles[0]
    transient_local = first.durability.name == 'TRANSIENT_LOCAL'
    return OfferedQos(reliable=first.reliability.name != 'BEST_EFFORT',
                      transient_local=transient_local,
                      depth=max(1, int(latched_count)) if transient_local else 100)
