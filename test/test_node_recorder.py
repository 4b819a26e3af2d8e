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

"""joint_state_recorder in-process: what it writes, max_messages, and a bad output path."""

from finger_synth.synthesis.recording import read_joint_state_log

import pytest

rclpy = pytest.importorskip('rclpy')
from finger_synth.nodes.joint_state_recorder import JointStateRecorder  # noqa: E402, I100
from finger_synth.nodes.runtime import StartupError  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

pytestmark = pytest.mark.ros


def test_records_until_max_messages(context, tmp_path):
    output = tmp_path / 'out' / 'states.jsonl'
    recorder = JointStateRecorder(context=context, parameter_overrides=[
        Parameter('output', value=str(output)), Parameter('max_messages', value=2),
        Parameter('topic', value='/recorder_test_states')])
    probe = rclpy.create_node('recorder_probe', context=context)
    publisher = probe.create_publisher(JointState, '/recorder_test_states', 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(recorder)
    executor.add_node(probe)
    try:
        for _ in range(300):
            if publisher.get_subscription_count():
                break
            executor.spin_once(timeout_sec=0.01)
        for k in range(3):
            msg = JointState(name=['a', 'b'], position=[0.5 * k, -1.0])
            msg.header.stamp.sec, msg.header.frame_id = 100 + k, 'spine_base_2'
            publisher.publish(msg)
        for _ in range(300):
            if recorder.done:
                break
            executor.spin_once(timeout_sec=0.01)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
    finally:
        executor.shutdown()
        recorder.close()
        probe.destroy_node()
        recorder.destroy_node()
    records = read_joint_state_log(output)
    assert [r.stamp_ns for r in records] == [100 * 10**9, 101 * 10**9]
    assert records[1].position.tolist() == [0.5, -1.0] and records[0].frame_id == 'spine_base_2'


@pytest.mark.parametrize('output, complaint', [
    ('file/states.jsonl', 'file: exists and is not a folder'),
    ('file/deeper/states.jsonl', 'file: exists and is not a folder'),
    ('folder', 'folder: is a folder, expected a file name')])
def test_an_output_that_cannot_be_written_is_a_start_up_error(context, tmp_path, output,
                                                              complaint):
    (tmp_path / 'file').write_text('')
    (tmp_path / 'folder').mkdir()
    with pytest.raises(StartupError, match='output') as caught:
        JointStateRecorder(context=context, parameter_overrides=[
            Parameter('output', value=str(tmp_path / output))])
    assert str(caught.value).endswith(f'{tmp_path}/{complaint}')


def test_an_output_that_fails_after_the_bag_leaves_no_bag_in_the_way_of_a_retry(context,
                                                                                tmp_path):
    (tmp_path / 'file').write_text('')
    bag = tmp_path / 'bag'
    with pytest.raises(StartupError, match='output'):
        JointStateRecorder(context=context, parameter_overrides=[
            Parameter('output', value=str(tmp_path / 'file' / 'states.jsonl')),
            Parameter('record_bag', value=str(bag))])
    assert not bag.exists()
    retry = JointStateRecorder(context=context, parameter_overrides=[
        Parameter('output', value=str(tmp_path / 'states.jsonl')),
        Parameter('record_bag', value=str(bag))])
    retry.destroy_node()
    assert (bag / 'metadata.yaml').is_file()


def test_a_negative_max_messages_is_a_start_up_error(context):
    with pytest.raises(StartupError, match='max_messages: expected 0 .* got -3'):
        JointStateRecorder(context=context,
                           parameter_overrides=[Parameter('max_messages', value=-3)])


def test_a_bag_that_exists_fails_the_start_before_the_output_is_truncated(context, tmp_path):
    output = tmp_path / 'states.jsonl'
    output.write_text('{"kept": true}\n')
    (tmp_path / 'bag').mkdir()
    with pytest.raises(StartupError, match='record_bag .*exists already'):
        JointStateRecorder(context=context, parameter_overrides=[
            Parameter('output', value=str(output)),
            Parameter('record_bag', value=str(tmp_path / 'bag'))])
    assert output.read_text() == '{"kept": true}\n'
