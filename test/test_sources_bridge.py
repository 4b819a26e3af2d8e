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

"""The bridge's decisions without rclpy: parameters, source choice, stamps, bodies held."""

from finger_synth.sensor.kinect import N_JOINTS, SensorFrame
from finger_synth.sources.base import SourceError
from finger_synth.sources.bridge import (BodyRegistry, check_parameters, FrameStamper,
                                         group_by_time, listening_address, make_source,
                                         PARAMETERS, poll_period, RateGate, SensorClock,
                                         start_source)
import numpy as np
import pytest


def defaults(**changes):
    values = {name: default for name, (default, _) in PARAMETERS.items()}
    values.update(changes)
    return values


def frame(time, body_id):
    return SensorFrame(time=time, positions=np.zeros((N_JOINTS, 3)),
                       orientations=np.tile([0.0, 0.0, 0.0, 1.0], (N_JOINTS, 1)),
                       tracking=np.full(N_JOINTS, 2, dtype=np.int8), body_id=body_id)


def test_sensor_clock_keeps_spacing_and_reanchors_on_jumps():
    clock = SensorClock(max_offset=0.5)
    assert clock.stamp(10.0, 1000.0) == 1000.0
    assert clock.stamp(10.1, 1000.3) == pytest.approx(1000.1)  # spacing kept, not receipt
    assert clock.stamp(2.0, 1000.4) == 1000.4  # backwards: a new anchor
    assert clock.stamp(9.0, 1000.5) == 1000.5  # too far ahead of now: a new anchor
    assert clock.stamp(float('nan'), 1001.0) == 1001.0
    assert clock.anchors == 3


def test_sensor_clock_anchor_settles_on_the_earliest_arrival():
    # The first frame came 20 ms late: the next, on time, lowers the anchor to itself.
    clock = SensorClock(max_offset=0.5, settle=1.0)
    assert clock.stamp(0.0, 100.020) == 100.020
    assert clock.stamp(0.1, 100.101) == pytest.approx(100.101)
    assert clock.stamp(0.2, 100.250) == pytest.approx(100.201)  # late frame: spacing kept
    # Less than a millisecond earlier: jitter, the spacing stays exact.
    assert clock.stamp(0.3, 100.3007) == pytest.approx(100.301)
    # Past the settling window the anchor holds, even for an earlier arrival.
    assert clock.stamp(1.2, 101.1005) == pytest.approx(101.201)
    assert clock.anchors == 1


def test_stamp_policy_follows_time_mode_and_the_sources_time_base():
    assert FrameStamper('sensor', 'sensor').stamp(10.0, 500.0) == 500.0  # first: anchored
    sensor = FrameStamper('sensor', 'sensor')
    sensor.stamp(10.0, 500.0)
    assert sensor.stamp(10.1, 500.3) == pytest.approx(500.1)
    assert FrameStamper('receipt', 'sensor').stamp(10.0, 500.0) == 500.0
    assert FrameStamper('sensor', 'ros').stamp(1234.5, 500.0) == 1234.5
    assert FrameStamper('sensor', 'ros').stamp(float('nan'), 500.0) == 500.0
    assert FrameStamper('sensor', 'none').stamp(3.0, 500.0) == 500.0


def test_polled_frames_group_per_sensor_frame_up_to_max_bodies():
    frames = [frame(1.0, b) for b in (1, 2, 3)] + [frame(2.0, 1)] + [frame(float('nan'), 4),
                                                                     frame(float('nan'), 5)]
    left_out = []
    groups = group_by_time(frames, max_bodies=2, left_out=left_out.append)
    firsts = [(t, [f.body_id for f in fs]) for t, fs in groups[:2]]
    assert firsts == [(1.0, [1, 2]), (2.0, [1])]
    assert [[f.body_id for f in fs] for _, fs in groups[2:]] == [[4], [5]]
    # The bridge warns of these (throttled); they were left out without a word.
    assert left_out == ['body 3: more than max_bodies 2 bodies in one sensor frame: left out']


def test_body_registry_forgets_quiet_bodies_and_bounds_how_many_it_holds():
    registry = BodyRegistry(timeout=2.0, max_held=3)
    assert registry.seen(1, 0.0) == [] and registry.seen(2, 0.5) == []
    assert registry.expire(1.9) == []
    assert registry.expire(2.0) == [1] and len(registry) == 1
    registry.seen(3, 2.1), registry.seen(4, 2.2)
    registry.seen(2, 2.3)  # seen again: now the most recent
    assert registry.seen(5, 2.4) == [3] and len(registry) == 3
    evicted = [b for k in range(100, 110) for b in registry.seen(k, 3.0)]
    assert len(registry) == 3 and evicted[:2] == [4, 2]
    with pytest.raises(SourceError):
        BodyRegistry(max_held=0)


def test_marker_gate_lets_through_at_most_rate_per_second():
    gate = RateGate(10.0)
    assert [gate.due(t) for t in (0.0, 0.05, 0.1, 0.12, 0.25)] == [True, False, True, False,
                                                                   True]
    assert gate.due(0.0)  # the clock ran backwards: open again
    with pytest.raises(SourceError, match='rate'):
        RateGate(0.0)


def test_parameters_and_source_choice_name_what_is_wrong(tmp_path):
    check_parameters(defaults())
    for changes, message in (({'source': 'kinect_v1'}, 'parameter source'),
                             ({'time_mode': 'wall'}, 'time_mode'),
                             ({'mount_xyz': [0.0, 1.0]}, 'mount_xyz'),
                             ({'mount_rpy': [0.0, float('nan'), 0.0]}, 'mount_rpy'),
                             ({'sensor_frame': ''}, 'sensor_frame'),
                             ({'marker_rate': 0.0}, 'marker_rate'),
                             ({'max_bodies': 0}, 'max_bodies'),
                             ({'max_clock_offset': -1.0}, 'max_clock_offset'),
                             ({'bvh_scale': 0.0}, 'bvh_scale'),
                             ({'bvh_scale': float('nan')}, 'bvh_scale'),
                             ({'warn_period': -1.0}, 'warn_period'),
                             ({'hand_body_ids': [1, -1]}, 'hand_body_ids')):
        with pytest.raises(SourceError, match=message):
            check_parameters(defaults(**changes))
    with pytest.raises(SourceError, match="source 'file': parameter file_path is empty"):
        make_source(defaults(source='file'))
    with pytest.raises(SourceError, match="source 'file' cannot start: .*missing.jsonl: "
                                          'cannot read: No such file or directory$'):
        start_source(defaults(source='file', file_path=str(tmp_path / 'missing.jsonl')))
    with pytest.raises(SourceError, match='parameter time_mode'):
        start_source(defaults(time_mode='wall'))
    osc = make_source(defaults(source='osc', port=0))
    assert osc.time_base == 'none' and poll_period(osc, 'osc') == osc.period
    json_tcp = make_source(defaults(source='json_stream', protocol='tcp'))
    assert json_tcp.receiver.protocol == 'tcp' and json_tcp.receiver.port == 9003
    azure = make_source(defaults(source='azure_kinect'))
    assert azure.time_base == 'ros'


def test_listening_address_names_network_sources_and_flags_remote_binds():
    class Bound:
        def __init__(self, host):
            self.address = (host, 9003)

    assert listening_address(Bound('127.0.0.1'), 'json_stream') == (' on 127.0.0.1:9003', False)
    assert listening_address(Bound('0.0.0.0'), 'osc') == (' on 0.0.0.0:9003', True)
    assert listening_address(Bound('0.0.0.0'), 'file') == ('', False)
