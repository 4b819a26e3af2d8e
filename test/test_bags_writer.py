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
The bag writer and reader: every message read back with its type, count, stamp and QoS.

Both storages (MCAP and SQLite 3) are exercised; the offered QoS text is checked in the three
places rosbag2 stores it (metadata.yaml, the storage file, and what rosbags parses back).
"""

import sqlite3

from finger_synth.bags.messages import JOINT_STATE, stamp_ns_of, TF_MESSAGE
from finger_synth.bags.qos import offered_qos_yaml, TF_STATIC_QOS
from finger_synth.bags.reader import bag_info, read_bag
from finger_synth.bags.writer import BagError, BagRecorder
import numpy as np
import pytest
from rosbags.interfaces import QosDurability, QosHistory, QosReliability
import yaml

# rosbag2 (yaml-cpp, format <= 8) text of keep-last 1, reliable, transient-local.
ROSBAG2_TF_STATIC_YAML = (
    '- history: 1\n  depth: 1\n  reliability: 1\n  durability: 1\n'
    '  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n'
    '  liveliness: 1\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n'
    '  avoid_ros_namespace_conventions: false')

START = 1_767_225_600 * 10**9
PERIOD = 33_333_333


def _write(path, storage, n_frames, rng):
    positions = rng.normal(size=(n_frames, 2))
    translations = rng.normal(size=(n_frames, 3))
    with BagRecorder(path, storage) as bag:
        bag.write_tf(START, [('world', 'kinect_sensor', [0.0, 0.0, 1.2], [0, 0, 0, 1])],
                     static=True)
        for i in range(n_frames):
            stamp = START + i * PERIOD
            bag.write_tf(stamp, [('kinect_sensor', 'wrist_right_1', translations[i],
                                  [0.0, 0.0, np.sin(0.1), np.cos(0.1)])])
            bag.write_joint_state('/finger_joint_states_ground_truth', stamp,
                                  ['rh_index_pip', 'rh_index_dip'], positions[i])
    return positions, translations


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_every_message_reads_back_with_type_count_stamp(tmp_path, storage):
    rng = np.random.default_rng(0)
    positions, translations = _write(tmp_path / 'bag', storage, 12, rng)
    info = bag_info(tmp_path / 'bag')
    assert info.storage == storage and info.version == 8
    assert {name: (t.msgtype, t.count) for name, t in info.topics.items()} == {
        '/tf_static': (TF_MESSAGE, 1), '/tf': (TF_MESSAGE, 12),
        '/finger_joint_states_ground_truth': (JOINT_STATE, 12)}
    assert info.message_count == 25
    assert info.start_ns == START
    read = list(read_bag(tmp_path / 'bag'))
    assert [m.log_time_ns for m in read] == sorted(m.log_time_ns for m in read)
    tf = [m.decode() for m in read if m.topic == '/tf']
    joints = [m.decode() for m in read if m.topic == '/finger_joint_states_ground_truth']
    for i, (message, state) in enumerate(zip(tf, joints)):
        transform = message.transforms[0]
        assert stamp_ns_of(transform.header.stamp) == START + i * PERIOD
        assert stamp_ns_of(state.header.stamp) == START + i * PERIOD
        assert transform.header.frame_id == 'kinect_sensor'
        assert transform.child_frame_id == 'wrist_right_1'
        got = transform.transform.translation
        np.testing.assert_allclose([got.x, got.y, got.z], translations[i])
        assert list(state.name) == ['rh_index_pip', 'rh_index_dip']
        np.testing.assert_allclose(state.position, positions[i])
    static = [m.decode() for m in read if m.topic == '/tf_static']
    assert static[0].transforms[0].child_frame_id == 'kinect_sensor'


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_tf_static_is_transient_local_in_metadata_and_storage(tmp_path, storage):
    _write(tmp_path / 'bag', storage, 2, np.random.default_rng(1))
    qos = bag_info(tmp_path / 'bag').topics['/tf_static'].qos
    assert len(qos) == 1
    assert qos[0].durability == QosDurability.TRANSIENT_LOCAL
    assert qos[0].reliability == QosReliability.RELIABLE
    assert qos[0].history == QosHistory.KEEP_LAST and qos[0].depth == 1
    assert bag_info(tmp_path / 'bag').topics['/tf'].qos[0].durability == QosDurability.VOLATILE
    metadata = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    topics = {t['topic_metadata']['name']: t['topic_metadata']
              for t in metadata['rosbag2_bagfile_information']['topics_with_message_count']}
    assert topics['/tf_static']['offered_qos_profiles'] == ROSBAG2_TF_STATIC_YAML
    if storage == 'sqlite3':
        (db,) = (tmp_path / 'bag').glob('*.db3')
        with sqlite3.connect(db) as connection:
            rows = dict(connection.execute('SELECT name, offered_qos_profiles FROM topics'))
        assert rows['/tf_static'] == ROSBAG2_TF_STATIC_YAML
    else:
        (mcap,) = (tmp_path / 'bag').glob('*.mcap')
        assert ROSBAG2_TF_STATIC_YAML.encode() in mcap.read_bytes()


def test_offered_qos_yaml_matches_rosbag2_text_and_parses_back():
    assert offered_qos_yaml([TF_STATIC_QOS]) == ROSBAG2_TF_STATIC_YAML
    assert offered_qos_yaml([]) == ''
    parsed = yaml.safe_load(offered_qos_yaml([TF_STATIC_QOS, TF_STATIC_QOS]))
    assert len(parsed) == 2 and parsed[1]['durability'] == 1


def test_bad_use_raises_bag_error_naming_the_bag(tmp_path):
    with pytest.raises(BagError, match='unknown storage'):
        BagRecorder(tmp_path / 'a', storage='rosbag1')
    (tmp_path / 'exists').mkdir()
    with pytest.raises(BagError, match='exists'):
        BagRecorder(tmp_path / 'exists')
    with pytest.raises(BagError, match='not a rosbag2 directory'):
        bag_info(tmp_path / 'exists')
    with pytest.raises(BagError, match=r'nope: no such directory$'):
        bag_info(tmp_path / 'nope')
    with BagRecorder(tmp_path / 'b') as bag:
        bag.write_joint_state('/joints', START, ['a'], [0.0])
        with pytest.raises(BagError, match='/joints already holds'):
            bag.write_tf(START, [], topic='/joints')
        with pytest.raises(ValueError, match=r'shape \(1,\)'):
            bag.write_joint_state('/joints', START, ['a'], [0.0, 1.0])
    with pytest.raises(BagError, match='closed'):
        bag.write_joint_state('/joints', START, ['a'], [0.0])


@pytest.mark.ros
def test_recorder_streams_raw_bytes_from_rclpy_serialisation(tmp_path):
    pytest.importorskip('rclpy')
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    message = JointState(name=['lh_thumb_ip'], position=[0.25])
    message.header.stamp.sec = 7
    with BagRecorder(tmp_path / 'raw', 'sqlite3') as bag:
        bag.write_raw('/finger_joint_states', JOINT_STATE, serialize_message(message),
                      7 * 10**9)
    (read,) = list(read_bag(tmp_path / 'raw'))
    decoded = read.decode()
    assert list(decoded.name) == ['lh_thumb_ip'] and decoded.position[0] == 0.25
    assert decoded.header.stamp.sec == 7 and read.log_time_ns == 7 * 10**9
