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
finger_synth_node in-process, without DDS processes.

The parameter table against config/finger_synth.yaml, start-up errors, and one TF message
through an executor (the tf2_ros_py way of testing a ROS layer).
"""

import json
from pathlib import Path

from finger_synth.evaluation.synthetic import waving_frames
from finger_synth.motion.finger_angles import joint_names
from finger_synth.sensor.tf_layout import skeleton_transforms

import numpy as np
import pytest
from ros_test_support import spin_until, write_synthetic_model
import yaml

rclpy = pytest.importorskip('rclpy')
from finger_synth.nodes import finger_synth_node, joint_state_recorder  # noqa: E402, I100
from finger_synth.nodes.finger_synth_node import FingerSynthNode  # noqa: E402
from finger_synth.nodes.parameters import resolve_package_uri  # noqa: E402
from finger_synth.nodes.runtime import StartupError  # noqa: E402
from finger_synth.nodes.tf_cdr import (ns_to_stamp, stamp_to_ns,  # noqa: E402
                                       transforms_from_message)
from geometry_msgs.msg import TransformStamped  # noqa: E402
from rclpy.exceptions import InvalidHandle  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]
SIDES = ('left', 'right')


@pytest.fixture(scope='module')
def model_file(tmp_path_factory):
    return write_synthetic_model(tmp_path_factory.mktemp('params_model') / 'synthetic.npz')


def test_config_file_holds_every_parameter_with_its_default():
    data = yaml.safe_load((REPO / 'config' / 'finger_synth.yaml').read_text())
    values = data['finger_synth_node']['ros__parameters']
    assert set(values) == set(finger_synth_node.PARAMETERS)
    for name, (default, _) in finger_synth_node.PARAMETERS.items():
        # Same value and same YAML type (1 is an integer to ROS, not a double).
        assert values[name] == default and type(values[name]) is type(default), name


def test_every_parameter_is_declared_read_only_with_a_description(context, model_file):
    node = FingerSynthNode(context=context, parameter_overrides=[
        Parameter('model_path', value=str(model_file)),
        Parameter('body_ids', value=[2, 3]), Parameter('hands', value='left')])
    try:
        for name in finger_synth_node.PARAMETERS:
            descriptor = node.describe_parameter(name)
            assert descriptor.read_only and descriptor.description, name
        assert node.synthesizer.config.body_ids == (2, 3)
        assert node.synthesizer.config.sides == ('left',)
        assert node.synthesizer.config.joint_limits  # the package URDF by default
    finally:
        node.destroy_node()
    for name, (default, description) in joint_state_recorder.PARAMETERS.items():
        assert description and not isinstance(default, Parameter.Type), name


def test_an_override_no_parameter_takes_is_warned_of_with_the_likely_name(context, model_file,
                                                                          capfd):
    node = FingerSynthNode(context=context, parameter_overrides=[
        Parameter('model_path', value=str(model_file)), Parameter('max_bodys', value=2),
        Parameter('zzz', value=1), Parameter('source', value='simulated')])
    try:
        warned = [line for line in capfd.readouterr().err.splitlines() if '[WARN]' in line]
        assert any("parameter 'max_bodys' is not one of this node's: ignored (did you mean "
                   "'max_bodies'?)" in line for line in warned), warned
        assert any("parameter 'zzz' is not one of this node's: ignored" in line
                   and 'did you mean' not in line for line in warned), warned
        assert not any('model_path' in line or 'use_sim_time' in line for line in warned)
        # The bridge's: a shared parameter file's '/**' section, not a typo.
        assert not any("'source'" in line for line in warned), warned
        assert node.synthesizer.config.max_bodies == 6
    finally:
        node.destroy_node()


@pytest.mark.parametrize('overrides, message', [
    ([], 'model_path is empty'),
    ([Parameter('model_path', value='/nonexistent/model.npz')], 'nonexistent/model.npz'),
    ([Parameter('hands', value='three')], "hands must be 'left', 'right' or 'both'"),
    ([Parameter('fallback', value='explode')],
     "fallback must be one of ease, hold, zero, got 'explode'"),
    ([Parameter('urdf_path', value='/nonexistent/hands.urdf')],
     'urdf_path: /nonexistent/hands.urdf: cannot read'),
    ([Parameter('body_ids', value=3)], r'body_ids: expected a list of integers .* got 3'),
    ([Parameter('drop_timeout', value=0.1)], 'drop_timeout'),
])
def test_start_up_errors_say_what_is_wrong(context, model_file, overrides, message):
    names = {p.name for p in overrides}
    if 'model_path' not in names and overrides:
        overrides = overrides + [Parameter('model_path', value=str(model_file))]
    with pytest.raises(StartupError, match=message):
        FingerSynthNode(context=context, parameter_overrides=overrides)


def test_a_node_that_cannot_start_is_destroyed_with_what_it_had_made(context, model_file):
    made = []

    class Watched(FingerSynthNode):
        def __init__(self, **kwargs):
            made.append(self)
            super().__init__(**kwargs)

    with pytest.raises(StartupError, match='status_rate must be >= 0'):
        Watched(context=context, parameter_overrides=[
            Parameter('model_path', value=str(model_file)),
            Parameter('status_rate', value=-1.0)])
    # It had its parameter-event and rosout publishers; no caller holds it to destroy it.
    (node,) = made
    assert list(node.publishers) == [] and list(node.subscriptions) == []
    with pytest.raises(InvalidHandle):
        node.get_name()


def test_a_failing_clean_up_does_not_hide_the_start_up_error(context):
    from finger_synth.nodes.runtime import destroyed_on_failure
    node = rclpy.create_node('half_built', context=context)

    def broken():
        raise RuntimeError('clean-up broke')

    node.destroy_node = broken
    with pytest.raises(StartupError, match='the real reason'):
        with destroyed_on_failure(node):
            raise StartupError('the real reason')
    del node.destroy_node
    node.destroy_node()


@pytest.mark.parametrize('signals', [1, 2])
def test_stop_signals_during_a_failed_start_do_not_cut_its_clean_up_short(signals):
    import os
    import signal
    from finger_synth.nodes.runtime import destroyed_on_failure, run_node
    steps = []

    class Failing:
        def __init__(self):
            self.inner = rclpy.create_node('failing_start')
            with destroyed_on_failure(self):
                raise StartupError('cannot start')

        def get_logger(self):
            return self.inner.get_logger()

        def destroy_node(self):
            # A user pressing Ctrl-C while the failed node closes its bag or log.
            for _ in range(signals):
                os.kill(os.getpid(), signal.SIGINT)
                steps.append('signalled')
            self.inner.destroy_node()
            steps.append('closed')

    assert run_node('failing_start', Failing, {}, args=['failing_start']) == 1
    assert steps == ['signalled'] * signals + ['closed']


def test_stamps_and_transforms_convert_exactly():
    msg = JointState()
    ns_to_stamp(1_797_156_996_164_663_087, msg.header.stamp)
    assert stamp_to_ns(msg.header.stamp) == 1_797_156_996_164_663_087
    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = 'kinect_sensor', 'wrist_right_1'
    t.transform.translation.x, t.transform.rotation.w = 0.25, 1.0
    ns_to_stamp(5, t.header.stamp)
    (got,) = transforms_from_message(TFMessage(transforms=[t]))
    assert got.stamp_ns == 5 and got.child == 'wrist_right_1'
    np.testing.assert_array_equal(got.translation, [0.25, 0.0, 0.0])
    np.testing.assert_array_equal(got.rotation, [0.0, 0.0, 0.0, 1.0])
    assert resolve_package_uri('package://finger_synth/urdf/hands.urdf').endswith('hands.urdf')
    assert resolve_package_uri('/a/b.urdf') == '/a/b.urdf'
    with pytest.raises(ValueError, match='no_such_package'):
        resolve_package_uri('package://no_such_package/x.urdf')


def tf_message(frame):
    msg = TFMessage()
    for parent, child, translation, rotation in skeleton_transforms(frame):
        t = TransformStamped()
        ns_to_stamp(int(frame.time * 1e9), t.header.stamp)
        t.header.frame_id, t.child_frame_id = parent, child
        (t.transform.translation.x, t.transform.translation.y,
         t.transform.translation.z) = translation
        (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
         t.transform.rotation.w) = rotation
        msg.transforms.append(t)
    return msg


def test_per_body_topics_come_and_go_with_the_body(context, model_file):
    node = FingerSynthNode(context=context, parameter_overrides=[
        Parameter('model_path', value=str(model_file)),
        Parameter('per_body_topics', value=True), Parameter('lost_timeout', value=0.1),
        Parameter('drop_timeout', value=0.3)])
    probe = rclpy.create_node('probe', context=context)
    received = []
    probe.create_subscription(JointState, '/finger_joint_states/body_3', received.append, 10)
    publisher = probe.create_publisher(TFMessage, '/tf', 100)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    topic = '/finger_joint_states/body_3'
    try:
        assert spin_until(executor, lambda: publisher.get_subscription_count() > 0)
        publisher.publish(tf_message(waving_frames(1, body_id=3, start_time=50.0)[0]))
        assert spin_until(executor, lambda: len(received) >= 1)
        assert received[0].header.frame_id == 'spine_base_3'
        assert probe.count_publishers(topic) == 1
        assert spin_until(executor, lambda: probe.count_publishers(topic) == 0)
        assert 3 not in node.synthesizer.bodies
    finally:
        executor.shutdown()
        probe.destroy_node()
        node.destroy_node()


def test_one_tf_message_in_one_joint_state_out_in_process(context, model_file):
    node = FingerSynthNode(context=context, parameter_overrides=[
        Parameter('model_path', value=str(model_file))])
    probe = rclpy.create_node('probe', context=context)
    received = []
    probe.create_subscription(JointState, '/finger_joint_states', received.append, 10)
    publisher = probe.create_publisher(TFMessage, '/tf', 100)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    try:
        frames = waving_frames(3, seed=1, start_time=1000.0)
        for _ in range(200):
            if publisher.get_subscription_count() and probe.count_publishers(
                    '/finger_joint_states'):
                break
            executor.spin_once(timeout_sec=0.01)
        for frame in frames:
            publisher.publish(tf_message(frame))
        for _ in range(300):
            if len(received) >= 3:
                break
            executor.spin_once(timeout_sec=0.01)
        assert [stamp_to_ns(m.header.stamp) for m in received] == \
            [int(f.time * 1e9) for f in frames]
        assert list(received[0].name) == joint_names('left') + joint_names('right')
        assert node.published == 3
    finally:
        executor.shutdown()
        probe.destroy_node()
        node.destroy_node()


def test_on_sim_time_tf_before_the_first_clock_is_skipped_and_the_body_kept(
        context, model_file):
    from rosgraph_msgs.msg import Clock
    node = FingerSynthNode(context=context, parameter_overrides=[
        Parameter('model_path', value=str(model_file)), Parameter('use_sim_time', value=True)])
    probe = rclpy.create_node('probe', context=context)
    received = []
    probe.create_subscription(JointState, '/finger_joint_states', received.append, 10)
    tf = probe.create_publisher(TFMessage, '/tf', 100)
    clock = probe.create_publisher(Clock, '/clock', 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    frames = waving_frames(4, seed=2, start_time=2000.0)
    try:
        assert spin_until(executor, lambda: tf.get_subscription_count() > 0
                          and clock.get_subscription_count() > 0)
        tf.publish(tf_message(frames[0]))
        spin_until(executor, lambda: False, timeout=0.5)
        assert received == [] and node.synthesizer.bodies == {}
        for frame in frames[1:]:
            stamp = Clock()
            ns_to_stamp(int(frame.time * 1e9), stamp.clock)
            clock.publish(stamp)
            assert spin_until(executor, lambda: node.get_clock().now().nanoseconds > 0)
            tf.publish(tf_message(frame))
            assert spin_until(executor, lambda n=len(received): len(received) > n)
        assert [stamp_to_ns(m.header.stamp) for m in received] == \
            [int(f.time * 1e9) for f in frames[1:]]
        assert list(node.synthesizer.bodies) == [frames[0].body_id]
    finally:
        executor.shutdown()
        probe.destroy_node()
        node.destroy_node()


def write_right_hand_model(path):
    from finger_synth.learn.features import HandFeatureSpec
    from finger_synth.evaluation.synthetic import make_synthetic_hhmm
    from finger_synth.learn.model import FingerModel
    from finger_synth.learn.model_file import save_model
    spec = HandFeatureSpec()
    save_model(FingerModel(hands={'right': make_synthetic_hhmm(3, 5, n_hand=spec.n_features,
                                                               seed=1)},
                           feature_spec=spec.to_dict(),
                           joint_names={'right': joint_names('right')}), path)
    return path


def test_hands_both_falls_back_to_a_one_handed_model_and_a_missing_side_fails(context,
                                                                              tmp_path):
    model = write_right_hand_model(tmp_path / 'right.npz')
    node = FingerSynthNode(context=context, parameter_overrides=[
        Parameter('model_path', value=str(model))])
    try:
        assert node.synthesizer.config.sides == ('right',)
    finally:
        node.destroy_node()
    with pytest.raises(StartupError, match="hands='left' but the model has only the right hand"):
        FingerSynthNode(context=context, parameter_overrides=[
            Parameter('model_path', value=str(model)), Parameter('hands', value='left')])


def test_wrong_typed_parameters_are_taken_or_refused_by_name(context, model_file):
    node = FingerSynthNode(context=context, parameter_overrides=[
        Parameter('model_path', value=str(model_file)), Parameter('hold_time', value=1),
        Parameter('switch_smoothing', value=3)])
    try:  # an integer for a float parameter is the float it means
        assert node.synthesizer.config.shaper.hold_time == 1.0
        assert isinstance(node.synthesizer.config.switch_smoothing, float)
    finally:
        node.destroy_node()
    for bad, message in ((Parameter('max_bodies', value='six'),
                          "parameter max_bodies: expected int like 6, got 'six'"),
                         (Parameter('per_body_topics', value=1), 'per_body_topics'),
                         (Parameter('body_ids', value=['a']), 'body_ids')):
        with pytest.raises(StartupError, match=message):
            FingerSynthNode(context=context, parameter_overrides=[
                Parameter('model_path', value=str(model_file)), bad])


def test_node_and_training_defaults_are_the_evaluated_settings():
    # What the README's tables measure (evaluation.methods) is what a user runs: the node's
    # read-out parameters and the training defaults behind `finger_synth train`.
    from finger_synth.evaluation.methods import OURS_ESTIMATOR, OURS_TRAINING
    from finger_synth.learn.readout_defaults import REGRESSION_MODES
    from finger_synth.learn.ridge_readout import LEARNED_BLEND
    from finger_synth.learn.training_params import TrainingParams
    table = finger_synth_node.PARAMETERS
    assert table['estimator_output'][0] == OURS_ESTIMATOR['output']
    assert REGRESSION_MODES[table['estimator_regression'][0]] == OURS_ESTIMATOR['regression']
    assert table['switch_smoothing'][0] == OURS_ESTIMATOR['smoothing']
    assert table['follow_time'][0] == OURS_ESTIMATOR['follow_time'] > 0
    assert table['follow_feedforward'][0] == OURS_ESTIMATOR['follow_feedforward']
    assert table['readout_blend'][0] == OURS_ESTIMATOR['readout_blend'] == LEARNED_BLEND
    assert TrainingParams(**OURS_TRAINING) == TrainingParams()


def test_the_node_runs_the_regression_it_is_given(context, model_file):
    from finger_synth.learn.readout_defaults import REGRESSION_MODES
    for word in ('none', 'state', 'pooled'):
        node = finger_synth_node.FingerSynthNode(context=context, parameter_overrides=[
            Parameter('model_path', value=str(model_file)),
            Parameter('estimator_regression', value=word)])
        try:
            estimator = node.synthesizer._new_hand('right').estimator
            assert estimator.regression == REGRESSION_MODES[word]
        finally:
            node.destroy_node()
    with pytest.raises(StartupError, match='estimator_regression'):
        finger_synth_node.FingerSynthNode(context=context, parameter_overrides=[
            Parameter('model_path', value=str(model_file)),
            Parameter('estimator_regression', value='ridge')])


def test_the_node_reads_out_the_share_the_model_learned_unless_given_one(context, tmp_path):
    from finger_synth.learn.model_file import load_model, save_model
    model = load_model(write_synthetic_model(tmp_path / 'plain.npz'))
    for hhmm in model.hands.values():
        hhmm.set_readout(np.zeros((hhmm.n_finger_features_, hhmm.n_hand_features)),
                         np.zeros(hhmm.n_finger_features_), 0.3)
    save_model(model, tmp_path / 'shared.npz')
    for given, expected in ((None, 0.3), (0.6, 0.6), (0.0, None)):
        overrides = [Parameter('model_path', value=str(tmp_path / 'shared.npz'))]
        if given is not None:
            overrides.append(Parameter('readout_blend', value=given))
        node = FingerSynthNode(context=context, parameter_overrides=overrides)
        try:
            ridge = node.synthesizer._new_hand('right').estimator._ridge
            assert (ridge and ridge.blend) == expected
            # What the start-up log says each hand runs.
            how = 'learned' if given is None else 'readout_blend'
            assert node.synthesizer.readout_shares()['right'] == (expected or 0.0, how)
        finally:
            node.destroy_node()
    with pytest.raises(StartupError, match=r'readout_blend must be in \[0, 1\] or -1'):
        FingerSynthNode(context=context, parameter_overrides=[
            Parameter('model_path', value=str(tmp_path / 'shared.npz')),
            Parameter('readout_blend', value=-0.5)])


def test_a_model_file_with_unusable_joint_names_is_a_start_up_error(context, tmp_path):
    good = write_synthetic_model(tmp_path / 'good.npz')
    # Written past save_model's own checks, as a hand-edited or foreign file would be.
    with np.load(good, allow_pickle=False) as archive:  # our own file: plain arrays
        members = {name: archive[name] for name in archive.files}
    document = json.loads(members['metadata'].tobytes().decode())
    document['joint_names']['left'] = ['a', 'b']
    members['metadata'] = np.frombuffer(json.dumps(document).encode(), dtype=np.uint8)
    with open(tmp_path / 'names.npz', 'wb') as stream:
        np.savez(stream, **members)
    with pytest.raises(StartupError, match='joint_names'):
        FingerSynthNode(context=context, parameter_overrides=[
            Parameter('model_path', value=str(tmp_path / 'names.npz'))])
