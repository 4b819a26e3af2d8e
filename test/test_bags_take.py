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
A take recorded as a bag holds exactly what the live graph would carry, frame for frame.

The take is a small seeded motion of the reference rig; the bag is read back and held against
the bridge's TF conversion of the same simulated frames and against the take's own finger
angles.
"""

from finger_synth.bags.messages import MARKER_ARRAY, stamp_ns_of
from finger_synth.bags.reader import bag_info, read_bag
from finger_synth.bags.take import (DEFAULT_START_STAMP_NS, GROUND_TRUTH_TOPIC, MARKER_TOPIC,
                                    record_take, TRACKING_TOPIC)
from finger_synth.bags.writer import BagError, BagRecorder
from finger_synth.cli import main as cli_main
from finger_synth.motion.bvh import Motion
from finger_synth.motion.bvh_reader import read_bvh
from finger_synth.motion.bvh_writer import write_bvh
from finger_synth.motion.finger_angles import finger_angles, joint_names
from finger_synth.motion.mapping import resolve_mapping
from finger_synth.motion.reference_rig import reference_skeleton
from finger_synth.motion.resample import resample
from finger_synth.sensor.kinect import SensorSkeleton
from finger_synth.sensor.tf_layout import (skeleton_transforms, tracking_from_key_values,
                                           tracking_key_values)
import numpy as np
import pytest
from rosbags.interfaces import QosDurability
from scipy.spatial.transform import Rotation


@pytest.fixture(scope='module')
def take(tmp_path_factory):
    """Write a 2 s, 120 fps take: arms and fingers swinging with seeded amplitudes."""
    skeleton = reference_skeleton()
    rng = np.random.default_rng(0)
    fps, n = 120, 240
    t = np.arange(n) / fps
    rotations = np.tile([0.0, 0.0, 0.0, 1.0], (n, len(skeleton.names), 1))
    for j, name in enumerate(skeleton.names):
        if 'Hand' in name or 'Arm' in name:
            angle = rng.uniform(0.1, 0.6) * np.sin(np.pi * t + j)
            rotations[:, j] = Rotation.from_euler('Z', angle[:, None]).as_quat()
    motion = Motion.from_local(skeleton, 1.0 / fps, rotations, np.tile([0.0, 1.0, 0.0], (n, 1)))
    path = tmp_path_factory.mktemp('take') / 'take.bvh'
    write_bvh(motion, path)
    return path


@pytest.fixture(scope='module')
def recorded(take, tmp_path_factory):
    return record_take(take, tmp_path_factory.mktemp('bags') / 'take', seed=4, progress=False)


def test_counts_types_and_qos(recorded):
    info = bag_info(recorded.path)
    counts = {name: t.count for name, t in info.topics.items()}
    assert counts == {'/tf_static': 1, '/tf': recorded.sensor_frames,
                      MARKER_TOPIC: recorded.sensor_frames,
                      TRACKING_TOPIC: recorded.sensor_frames,
                      GROUND_TRUTH_TOPIC: recorded.truth_frames}
    assert recorded.truth_frames == 60  # 2 s at 30 Hz, first and last frame included
    # The default simulated sensor drops some frames, never most of them.
    assert 0.8 * recorded.truth_frames <= recorded.sensor_frames <= recorded.truth_frames
    assert info.topics[MARKER_TOPIC].msgtype == MARKER_ARRAY
    static = info.topics['/tf_static'].qos[0]
    assert static.durability == QosDurability.TRANSIENT_LOCAL and static.depth == 1


def test_tf_is_the_bridge_conversion_of_each_simulated_frame(recorded):
    sensor = recorded.sensor
    assert isinstance(sensor, SensorSkeleton)
    messages = [m.decode() for m in read_bag(recorded.path, ['/tf'])]
    assert len(messages) == len(sensor)
    assert list(read_bag(recorded.path, ['/no_such_topic'])) == []  # not the whole bag
    for i, message in enumerate(messages):
        expected = skeleton_transforms(sensor.frame(i), 'kinect_sensor')
        assert len(message.transforms) == len(expected)
        for got, (parent, child, translation, rotation) in zip(message.transforms, expected):
            assert stamp_ns_of(got.header.stamp) == \
                DEFAULT_START_STAMP_NS + int(round(sensor.times[i] * 1e9))
            assert (got.header.frame_id, got.child_frame_id) == (parent, child)
            t, q = got.transform.translation, got.transform.rotation
            np.testing.assert_array_equal([t.x, t.y, t.z], translation)
            np.testing.assert_array_equal([q.x, q.y, q.z, q.w], rotation)


def test_markers_and_tracking_sit_on_the_tf_frames(recorded):
    tf = [m.decode() for m in read_bag(recorded.path, ['/tf'])]
    markers = [m.decode() for m in read_bag(recorded.path, [MARKER_TOPIC])]
    tracking = [m.decode() for m in read_bag(recorded.path, [TRACKING_TOPIC])]
    for i, (transforms, array, report) in enumerate(zip(tf, markers, tracking)):
        bones, joints = array.markers
        assert (bones.ns, joints.ns) == ('bones', 'joints')
        assert joints.header.frame_id == 'kinect_sensor'
        assert joints.header.stamp == transforms.transforms[0].header.stamp
        got = np.array([[p.x, p.y, p.z] for p in joints.points])
        want = np.array([[t.transform.translation.x, t.transform.translation.y,
                          t.transform.translation.z] for t in transforms.transforms])
        np.testing.assert_array_equal(got, want)
        assert len(bones.points) % 2 == 0 and len(joints.colors) == len(joints.points)
        (status,) = report.status
        pairs = [(v.key, v.value) for v in status.values]
        assert pairs == tracking_key_values(recorded.sensor.frame(i))
        np.testing.assert_array_equal(
            tracking_from_key_values(pairs) > 0, recorded.sensor.frame(i).tracking > 0)


def test_tf_static_holds_mount_and_hand_attachments(recorded):
    (static,) = [m.decode() for m in read_bag(recorded.path, ['/tf_static'])]
    pairs = [(t.header.frame_id, t.child_frame_id) for t in static.transforms]
    assert pairs == [('world', 'kinect_sensor'), ('kinect_sensor', 'body_1/hands_root'),
                     ('wrist_left_1', 'body_1/lh_mount'), ('wrist_right_1', 'body_1/rh_mount')]
    assert static.transforms[0].transform.translation.z == 1.0


def test_ground_truth_is_the_takes_finger_angles(take, recorded):
    motion = read_bvh(take)
    mapping = resolve_mapping(None, motion.skeleton)
    resampled = resample(motion, 30.0)
    want = np.hstack([finger_angles(resampled, mapping, 'left'),
                      finger_angles(resampled, mapping, 'right')])
    states = [m.decode() for m in read_bag(recorded.path, [GROUND_TRUTH_TOPIC])]
    assert len(states) == len(want)
    assert list(states[0].name) == joint_names('left') + joint_names('right')
    np.testing.assert_allclose([s.position for s in states], want)
    stamps = [stamp_ns_of(s.header.stamp) for s in states]
    assert stamps == [DEFAULT_START_STAMP_NS + int(round(k / 30.0 * 1e9))
                      for k in range(len(want))]
    assert np.ptp(want) > 0.1, 'the take should move its fingers'
    # Named by the body's root frame, as the synthesis node names its output.
    assert {s.header.frame_id for s in states} == {'spine_base_1'}


def test_bag_command_writes_sqlite3_and_reports_errors(take, tmp_path, capsys):
    out_dir = tmp_path / 'new' / 'b'
    assert cli_main(['bag', '--take', str(take), '--out', str(out_dir),
                     '--storage', 'sqlite3', '--no-noise']) == 0
    captured = capsys.readouterr()
    assert 'sqlite3, rosbag2 format 8' in captured.out and 'transient_local' in captured.out
    info = bag_info(out_dir)
    assert info.topics['/tf'].count == info.topics[GROUND_TRUTH_TOPIC].count == 60
    # Progress counts the frames the summary names; the summary counts messages.
    assert 'take.bvh: 120/120 frames (sensor and ground truth)' in captured.err
    assert (f'{info.message_count} messages from 60 sensor and 60 ground-truth frames'
            in captured.out)
    assert cli_main(['bag', '--take', str(tmp_path / 'missing.bvh'),
                     '--out', str(tmp_path / 'c')]) == 2
    err = capsys.readouterr().err
    assert err.startswith('bag: error: ') and 'missing.bvh' in err
    assert cli_main(['bag', '--take', str(take), '--out', str(out_dir)]) == 2
    err = capsys.readouterr().err
    assert err == f'bag: error: {out_dir}: exists already (the bag directory must be new)\n'


@pytest.mark.parametrize('start', ['2147483647', '1e30'])  # the last frame's, the first's
def test_stamps_past_2038_are_refused_before_the_bag_exists(take, tmp_path, capsys, start):
    # builtin_interfaces/Time has int32 seconds: rosbags raised struct.error half-way through.
    out_dir = tmp_path / 'late'
    assert cli_main(['bag', '--take', str(take), '--out', str(out_dir),
                     '--start-stamp', start]) == 2
    err = capsys.readouterr().err
    assert err.startswith('bag: error: stamp ') and 'past 2038-01-19T03:14:07Z' in err, err
    assert 'Traceback' not in err and not out_dir.exists()


def test_bag_recorder_names_an_existing_directory_once(tmp_path):
    with pytest.raises(BagError) as error:
        BagRecorder(tmp_path)
    assert str(error.value) == f'{tmp_path}: exists already'


def test_a_centimetre_take_is_detected_and_gives_the_same_bag(take, recorded, tmp_path):
    centimetres = tmp_path / 'take_cm.bvh'
    write_bvh(read_bvh(take, scale=100.0), centimetres)
    again = record_take(centimetres, tmp_path / 'cm', seed=4, progress=False)
    assert again.counts == recorded.counts
    got = [m.decode() for m in read_bag(again.path, ['/tf'])]
    want = [m.decode() for m in read_bag(recorded.path, ['/tf'])]
    for a, b in zip(got, want):
        ta, tb = a.transforms[5].transform.translation, b.transforms[5].transform.translation
        np.testing.assert_allclose([ta.x, ta.y, ta.z], [tb.x, tb.y, tb.z], atol=1e-6)
    for side in ('left', 'right'):
        np.testing.assert_allclose(again.truth[side], recorded.truth[side], atol=1e-6)
