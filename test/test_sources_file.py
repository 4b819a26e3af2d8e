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

"""The JSON skeleton message and the file source: round trips, bounds, errors naming the field."""

import json

from finger_synth.sensor.kinect import JOINT_INDEX, JOINTS, N_JOINTS, SensorFrame, TrackingState
from finger_synth.sources.body_json import (BodyFormatError, encode_message, MAX_BODIES,
                                            MAX_MESSAGE_BYTES, parse_message)
from finger_synth.sources.file_source import (FileSource, read_skeleton_stream,
                                              SkeletonFileError, write_skeleton_stream)

import numpy as np
import pytest
from scipy.spatial.transform import Rotation


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def make_frame(t=0.0, body_id=1, seed=0):
    rng = np.random.default_rng(seed)
    positions = rng.uniform(-1.0, 1.0, size=(N_JOINTS, 3)) + [0.0, 0.0, 2.5]
    orientations = Rotation.random(N_JOINTS, random_state=seed).as_quat()
    tracking = np.full(N_JOINTS, TrackingState.TRACKED, dtype=np.int8)
    tracking[JOINT_INDEX['FootLeft']] = TrackingState.NOT_TRACKED
    positions[JOINT_INDEX['FootLeft']] = np.nan
    orientations[JOINT_INDEX['FootLeft']] = np.nan
    tracking[JOINT_INDEX['HandRight']] = TrackingState.INFERRED
    orientations[JOINT_INDEX['Head']] = np.nan
    return SensorFrame(t, positions, orientations, tracking, body_id)


def assert_same(a, b, atol):
    np.testing.assert_array_equal(a.tracking, b.tracking)
    np.testing.assert_allclose(a.positions, b.positions, atol=atol)
    both = np.isfinite(a.orientations).all(axis=1)
    np.testing.assert_array_equal(both, np.isfinite(b.orientations).all(axis=1))
    dots = np.abs(np.sum(a.orientations[both] * b.orientations[both], axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=atol)
    assert a.body_id == b.body_id


def test_message_round_trip_keeps_bodies_states_and_time():
    frames = [make_frame(12.5, 1, 0), make_frame(12.5, 4, 1)]
    text = encode_message(frames)
    back = parse_message(text)
    assert [f.body_id for f in back] == [1, 4]
    for a, b in zip(frames, back):
        assert_same(a, b, atol=1e-5)
        assert b.time == 12.5


def test_message_without_time_and_with_sdk_zero_quaternions():
    message = {'bodies': [{'id': 2, 'joints': {
        'WristRight': {'p': [0.1, 0.2, 2.0], 'q': [0, 0, 0, 0], 's': 'Tracked'},
        'ElbowRight': {'p': [0.1, 0.0, 2.0], 's': 1},
        'HandRight': {'s': 'NotTracked'}}}]}
    (frame,) = parse_message(json.dumps(message))
    assert np.isnan(frame.time)
    wrist = JOINT_INDEX['WristRight']
    assert np.isnan(frame.orientations[wrist]).all()  # zeros mean "no orientation"
    assert frame.tracking[JOINT_INDEX['ElbowRight']] == TrackingState.INFERRED
    assert frame.tracking[JOINT_INDEX['HandRight']] == TrackingState.NOT_TRACKED
    assert int((frame.tracking != 0).sum()) == 2


def test_quaternions_are_normalised():
    message = {'t': 1, 'bodies': [{'id': 1, 'joints': {
        'SpineBase': {'p': [0, 0, 2], 'q': [0, 0, 0, 1.2]}}}]}
    (frame,) = parse_message(json.dumps(message))
    np.testing.assert_allclose(frame.orientations[0], [0, 0, 0, 1.0])


def _body(**joint):
    entry = {'p': [0.0, 0.0, 2.0], 's': 'Tracked'}
    entry.update(joint)
    return {'t': 0.0, 'bodies': [{'id': 1, 'joints': {'WristLeft': entry}}]}


@pytest.mark.parametrize('message, field', [
    ('not json', 'not a JSON object'),
    ('[1, 2]', 'not a JSON object'),
    ('{"t": 0}', 'bodies'),
    ('{"t": "soon", "bodies": []}', 't'),
    ('{"t": 1e300, "bodies": []}', 't'),
    (json.dumps({'bodies': [{'id': -1, 'joints': {}}]}), r'bodies\[0\].id'),
    (json.dumps({'bodies': [{'id': True, 'joints': {}}]}), r'bodies\[0\].id'),
    (json.dumps({'bodies': [{'id': 1, 'joints': []}]}), r'bodies\[0\].joints'),
    (json.dumps({'bodies': [{'id': 1, 'joints': {'Tail': {'p': [0, 0, 0]}}}]}), 'Tail'),
    (json.dumps(_body(p=[0, 0])), r'WristLeft.p'),
    (json.dumps(_body(p=[0, 0, 'x'])), r'WristLeft.p\[2\]'),
    (json.dumps(_body(p=[0, 0, 1e6])), r'WristLeft.p\[2\]'),
    (json.dumps(_body(q=[0, 0, 0.1, 0.1])), r'WristLeft.q'),
    (json.dumps(_body(s='Maybe')), r'WristLeft.s'),
    (json.dumps({'bodies': [{'id': 1, 'joints': {}}, {'id': 1, 'joints': {}}]}), 'repeated'),
    (json.dumps({'bodies': [{'id': i, 'joints': {}} for i in range(MAX_BODIES + 1)]}),
     'exceed'),
    ('[' * 100000, 'exceeds'),
    ('[' * 5000 + ']' * 5000, 'not a JSON object: nested too deeply'),
    ('{"bodies": [], "x": ' + '9' * 5000 + '}', 'not a JSON object: a number of more than'),
])
def test_malformed_messages_raise_naming_the_field(message, field):
    with pytest.raises(BodyFormatError, match=field):
        parse_message(message)


def test_message_size_is_bounded():
    big = {'bodies': [], 'pad': 'x' * MAX_MESSAGE_BYTES}
    with pytest.raises(BodyFormatError, match='exceeds'):
        parse_message(json.dumps(big))


def test_file_round_trip(tmp_path):
    groups = [[make_frame(0.1 * k, 1, k), make_frame(0.1 * k, 2, 50 + k)] for k in range(5)]
    path = write_skeleton_stream(tmp_path / 'take.jsonl', groups)
    first = path.read_text().splitlines()[0]
    assert json.loads(first) == {'format': 'finger_synth.skeleton_stream', 'version': 1}
    back = read_skeleton_stream(path)
    assert [t for t, _ in back] == pytest.approx([0.1 * k for k in range(5)])
    for original, (_, frames) in zip(groups, back):
        for a, b in zip(original, frames):
            assert_same(a, b, atol=1e-5)


def test_file_errors_name_file_and_line(tmp_path):
    path = tmp_path / 'bad.jsonl'
    good = encode_message([make_frame(0.0)])
    path.write_text(good + '\n\n' + '{"t": 1, "bodies": [{"id": 1, "joints": {"Knee": {}}}]}\n')
    with pytest.raises(SkeletonFileError, match=r'bad.jsonl:3: .*Knee') as info:
        read_skeleton_stream(path)
    assert info.value.line == 3
    path.write_text(encode_message([make_frame(1.0)]) + '\n' + encode_message([make_frame(0.5)]))
    with pytest.raises(SkeletonFileError, match=r':2: .*does not increase'):
        read_skeleton_stream(path)
    path.write_text('{"format": "something else", "version": 1}\n')
    with pytest.raises(SkeletonFileError, match=':1: not a finger_synth'):
        read_skeleton_stream(path)
    # No line to blame: the path alone, then why.
    with pytest.raises(SkeletonFileError, match=r'missing.jsonl: cannot read: No such file') \
            as info:
        read_skeleton_stream(tmp_path / 'missing.jsonl')
    assert info.value.line is None
    with pytest.raises(SkeletonFileError, match=f'{tmp_path.name}: cannot read: Is a directory'):
        read_skeleton_stream(tmp_path)
    path.write_text('')
    with pytest.raises(SkeletonFileError, match=r'bad.jsonl: no frames'):
        read_skeleton_stream(path)


# What json refuses with other errors than JSONDecodeError: a 5,000-digit integer (Python's
# integer-conversion limit, a plain ValueError), deep nesting; and a header that is no object.
@pytest.mark.parametrize('text, cause', [
    ('{"t": 1, "x": ' + '9' * 5000 + ', "bodies": []}',
     ':1: not a JSON object: a number of more than 4300 digits'),
    ('{"t": 1, "bodies": ' + '[' * 60000, ':1: not a JSON object: nested too deeply'),
    ('{"format": ' + '1' * 5000 + '}', ':1: bad header: not a JSON object: a number'),
    ('["format"]', ':1: not a finger_synth.skeleton_stream version 1 file'),
])
def test_a_line_json_refuses_otherwise_names_the_file_and_line(tmp_path, text, cause):
    path = tmp_path / 'odd.jsonl'
    path.write_text(text + '\n' + encode_message([make_frame(1.0)]) + '\n')
    with pytest.raises(SkeletonFileError) as info:
        read_skeleton_stream(path)
    assert str(info.value).startswith(f'{path}{cause}'), str(info.value)


def test_lines_without_time_are_spaced_by_the_default_period(tmp_path):
    path = tmp_path / 'untimed.jsonl'
    body = {'id': 1, 'joints': {'SpineBase': {'p': [0, 0, 2]}}}
    path.write_text('\n'.join(json.dumps({'bodies': [body]}) for _ in range(3)))
    assert [t for t, _ in read_skeleton_stream(path, 0.05)] == pytest.approx([0, 0.05, 0.1])


def test_file_source_replays_in_real_time_and_loops_with_increasing_times(tmp_path):
    path = write_skeleton_stream(tmp_path / 'take.jsonl',
                                 [[make_frame(10.0 + 0.5 * k, 1, k)] for k in range(3)])
    clock = FakeClock()
    source = FileSource(path, loop=True, clock=clock)
    with source:
        assert source.period == pytest.approx(0.5)
        assert [f.time for f in source.poll()] == [10.0]
        assert source.poll() == []
        clock.now += 0.5
        assert [f.time for f in source.poll()] == [10.5]
        clock.now += 1.0  # 10.0 + 1.5 is the first frame of the second loop
        assert [f.time for f in source.poll()] == [11.0, 11.5]
    once = FileSource(path, loop=False, clock=clock)
    once.start()
    assert len(once.poll()) == 1  # the replay clock starts at the first poll
    clock.now += 10.0
    assert len(once.poll()) == 2 and once.finished and once.poll() == []


def test_file_source_speed_factor(tmp_path):
    path = write_skeleton_stream(tmp_path / 'take.jsonl',
                                 [[make_frame(0.2 * k, 1, k)] for k in range(4)])
    clock = FakeClock()
    source = FileSource(path, loop=False, speed=2.0, clock=clock)
    source.start()
    source.poll()
    clock.now += 0.2  # two frames' worth at double speed
    assert [f.time for f in source.poll()] == pytest.approx([0.2, 0.4])


def test_joint_names_are_the_sdk_names():
    text = encode_message([make_frame(0.0)])
    names = set(json.loads(text)['bodies'][0]['joints'])
    assert names == set(JOINTS) - {'FootLeft'}
