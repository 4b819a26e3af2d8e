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
finger_synth_node on the real middleware: a separate node process fed over DDS by this test.

Only what the ROS adapter adds is checked here: message conversion both ways (stamps, names,
frame ids, the status topic), the fallback timer of a lost body, raw TF parsing of garbage,
start-up failure and the bag. The synthesis scenarios themselves (held, out-of-order,
restart, fallback values) are test_synthesis_core's, in-process and without sleeps. One node
process serves the whole module; each case uses its own body id.
"""

from pathlib import Path
import threading
import time

from finger_synth.bags.reader import read_bag
from finger_synth.evaluation.synthetic import waving_frames
from finger_synth.learn.model_file import load_model
from finger_synth.motion.finger_angles import joint_names
from finger_synth.sensor.tf_layout import frame_from_transforms, skeleton_transforms

import numpy as np
import pytest
from ros_test_support import (core_estimates, start_logged_node, stop_logged_node, wait_for,
                              write_synthetic_model)

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402, I100
from finger_synth.nodes.endpoint_matching import wait_matched  # noqa: E402
from geometry_msgs.msg import TransformStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]
RATE = 30.0
SIDES = ('left', 'right')
NAMES = joint_names('left') + joint_names('right')
# status_rate 0: a status per frame, so that the tests can read every frame's modes.
NODE_PARAMS = {'lost_timeout': 0.3, 'drop_timeout': 1.2, 'hold_time': 0.1,
               'restart_jump': 1.0, 'warn_period': 0.5, 'status_rate': 0.0}


def tf_message(transforms, stamp_ns):
    msg = TFMessage()
    for parent, child, translation, rotation in transforms:
        t = TransformStamped()
        t.header.stamp.sec, t.header.stamp.nanosec = divmod(int(stamp_ns), 10**9)
        t.header.frame_id = parent
        t.child_frame_id = child
        (t.transform.translation.x, t.transform.translation.y,
         t.transform.translation.z) = (float(v) for v in translation)
        (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
         t.transform.rotation.w) = (float(v) for v in rotation)
        msg.transforms.append(t)
    return msg


def ns_of(stamp):
    return stamp.sec * 10**9 + stamp.nanosec


class Harness:
    """This test's own rclpy node: publishes /tf, records JointState and status by body."""

    def __init__(self):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('finger_synth_test_harness', context=self.context)
        self.tf = self.node.create_publisher(TFMessage, '/tf', 100)
        self.lock = threading.Lock()
        self.states = {}
        self.statuses = {}
        self.node.create_subscription(JointState, '/finger_joint_states', self._on_state, 100)
        self.node.create_subscription(DiagnosticArray, '/finger_synth/status', self._on_status,
                                      100)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _on_state(self, msg):
        body = int(msg.header.frame_id.rsplit('_', 1)[1])
        with self.lock:
            self.states.setdefault(body, []).append(
                (ns_of(msg.header.stamp), list(msg.name), np.array(msg.position)))

    def _on_status(self, msg):
        with self.lock:
            for status in msg.status:
                body = int(status.hardware_id.rsplit('_', 1)[1])
                self.statuses.setdefault(body, []).append(
                    {kv.key: kv.value for kv in status.values})

    def received(self, body):
        with self.lock:
            return list(self.states.get(body, []))

    def status(self, body):
        with self.lock:
            return list(self.statuses.get(body, []))

    def publish(self, transforms, stamp_ns, pace=True):
        self.tf.publish(tf_message(transforms, stamp_ns))
        if pace:
            time.sleep(1.0 / RATE)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def start_node(model_path, log_path, **params):
    return start_logged_node('finger_synth.nodes.finger_synth_node', log_path,
                             {'model_path': model_path, **params},
                             REPO / 'config' / 'finger_synth.yaml')


@pytest.fixture(scope='module')
def model_file(tmp_path_factory):
    return write_synthetic_model(tmp_path_factory.mktemp('node_model') / 'synthetic.npz')


@pytest.fixture(scope='module')
def graph(model_file, tmp_path_factory):
    log_path = tmp_path_factory.mktemp('node_log') / 'finger_synth_node.log'
    process = start_node(model_file, log_path, **NODE_PARAMS)
    harness = Harness()
    try:
        matched = wait_matched(harness, timeout=20.0)
        assert matched, 'the node never appeared on /tf: ' + log_path.read_text()
        yield harness, process, log_path
    finally:
        harness.close()
        stop_logged_node(process)


def body_frames(n, body_id, seed, start_time=None):
    start = time.time() if start_time is None else start_time
    return waving_frames(n, body_id=body_id, seed=seed, start_time=start,
                         lateral=0.5 * body_id)


def stamp_ns(frame):
    return int(round(frame.time * 1e9))


def reference(model_file, sent):
    """Return the core estimator on what was sent, ``[(stamp_ns, transforms, body), ...]``."""
    frames = [frame_from_transforms(transforms, body, time=stamp * 1e-9)
              for stamp, transforms, body in sent]
    return core_estimates(load_model(model_file), frames, clip_names=NAMES)


def answers(harness, body, sent):
    """
    Return the JointStates of ``body`` that answer frames in ``sent``, in arrival order.

    Lost-body fallback frames (the test paused longer than lost_timeout) are left out.
    """
    stamps = {s[0] for s in sent}
    return [g for g in harness.received(body) if g[0] in stamps]


def seen(harness, body):
    """Return the status of every frame of ``body`` that was not a lost-body fallback frame."""
    return [s for s in harness.status(body) if s['lost'] == 'false']


def send(harness, frames, edit=None):
    """Publish frames at 30 Hz; ``edit(i, transforms)`` may change a frame's transforms."""
    sent = []
    for i, frame in enumerate(frames):
        transforms = skeleton_transforms(frame)
        if edit is not None:
            transforms = edit(i, transforms)
        harness.publish(transforms, stamp_ns(frame))
        sent.append((stamp_ns(frame), transforms, frame.body_id))
    return sent


def test_outputs_equal_the_core_estimator_on_the_same_frames(graph, model_file):
    harness, process, _ = graph
    frames = body_frames(45, body_id=1, seed=1)
    sent = send(harness, frames)
    assert wait_for(lambda: len(answers(harness, 1, sent)) >= len(frames))
    got = answers(harness, 1, sent)
    assert [g[0] for g in got] == [s[0] for s in sent]  # one per input frame, input stamps
    assert all(g[1] == NAMES for g in got)
    np.testing.assert_array_equal(np.array([g[2] for g in got]),
                                  reference(model_file, sent))
    statuses = seen(harness, 1)
    assert len(statuses) == len(frames)  # one status per answered frame
    assert {s['left.mode'] for s in statuses} == {'tracking'}
    # Two estimator steps take time: 0.000 would mean the node timed nothing.
    assert all(float(s['latency_ms']) > 0.0 for s in statuses)
    assert process.poll() is None


def test_a_lost_body_gets_fallback_frames_from_the_timer_until_it_is_dropped(graph):
    harness, process, log_path = graph
    frames = body_frames(15, body_id=5, seed=6)
    sent = send(harness, frames)
    assert wait_for(lambda: 'body 5: dropped' in log_path.read_text(), timeout=10.0)
    got = harness.received(5)
    lost = [s for s in harness.status(5) if s['lost'] == 'true']
    # Between lost_timeout (0.3 s) and drop_timeout (1.2 s) the 30 Hz timer publishes.
    assert len(lost) >= 10 and len(got) == len(sent) + len(lost)
    assert [g[0] for g in got[:len(sent)]] == [s[0] for s in sent]
    assert all(np.all(np.isfinite(g[2])) and g[1] == NAMES for g in got[len(sent):])
    count = len(harness.received(5))
    time.sleep(0.3)
    assert len(harness.received(5)) == count  # dropped: nothing more is published
    assert process.poll() is None


def test_garbage_input_leaves_the_node_running(graph):
    harness, process, _ = graph
    now = time.time_ns()
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    garbage = [
        [('kinect_sensor', 'wrist_right_99999999999', np.zeros(3), identity)],
        [('kinect_sensor', 'wrist_right_6', np.full(3, np.inf), np.zeros(4))],
        [('', '', np.zeros(3), identity)],
        [('kinect_sensor', f'{j}_6', np.full(3, 1e300), np.full(4, np.nan))
         for j in ('spine_base', 'spine_shoulder', 'hip_left', 'hip_right', 'shoulder_left',
                   'elbow_left', 'wrist_left', 'hand_left', 'shoulder_right', 'elbow_right',
                   'wrist_right', 'hand_right')],
    ]
    for k, transforms in enumerate(garbage):
        harness.publish(transforms, now + k)
    harness.publish([], now + 10)
    frames = body_frames(5, body_id=7, seed=8)
    send(harness, frames)
    assert wait_for(lambda: len(harness.received(7)) >= 5)
    # Body 6's frames are absurd: answered, finite, and flagged invalid, not skipped.
    assert wait_for(lambda: len(harness.received(6)) >= 1)
    assert all(np.all(np.isfinite(g[2])) for g in harness.received(6))
    validity = {(s['left.valid'], s['right.valid']) for s in harness.status(6)}
    assert validity == {('false', 'false')}
    assert process.poll() is None


def test_a_model_that_fails_to_load_stops_the_node_with_an_error(tmp_path, model_file):
    broken = tmp_path / 'broken.npz'
    broken.write_bytes(model_file.read_bytes()[:1000])
    process = start_node(broken, tmp_path / 'broken.log')
    try:
        assert process.wait(timeout=20) != 0
    finally:
        stop_logged_node(process)
    text = (tmp_path / 'broken.log').read_text()
    assert 'broken.npz' in text and 'cannot load model_path' in text


def test_record_bag_holds_what_the_node_published(graph, model_file, tmp_path):
    harness, _, _ = graph
    bag = tmp_path / 'bag'
    process = start_node(model_file, tmp_path / 'bag_node.log', record_bag=str(bag),
                         output_topic='/recorded_finger_joint_states')
    topic = '/recorded_finger_joint_states'
    heard = []
    # This node's own output is what its bag must hold: the test waits for that, not for the
    # module's node (on a loaded machine one can answer well before the other).
    recorded = harness.node.create_subscription(JointState, topic, heard.append, 100)
    try:
        # Both nodes must hear the first frame: the module's and this one.
        assert wait_for(lambda: recorded.get_publisher_count() > 0
                        and harness.tf.get_subscription_count() >= 2, 20.0)
        sent = send(harness, body_frames(10, body_id=8, seed=9))
        assert wait_for(lambda: len(harness.received(8)) >= 10 and len(heard) >= 10)
        time.sleep(0.3)
    finally:
        stop_logged_node(process)
        harness.node.destroy_subscription(recorded)
    assert process.returncode == 0, (tmp_path / 'bag_node.log').read_text()
    stored = [m.decode() for m in read_bag(bag) if m.topic == '/recorded_finger_joint_states']
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in stored]
    assert stamps[:10] == [s[0] for s in sent]
    np.testing.assert_array_equal(np.array([m.position for m in stored[:10]]),
                                  np.array([g[2] for g in harness.received(8)[:10]]))


def test_the_end_of_a_burst_of_warnings_is_logged_once_its_period_is_over(graph):
    harness, process, log_path = graph

    def poison(i, transforms):
        return [(parent, child, np.full(3, np.nan) if child.startswith('wrist_right') else t, q)
                for parent, child, t, q in transforms]

    # Three invalid frames within warn_period (0.5 s): one warning, two held back; then
    # nothing more arrives but the timer's lost-body frames.
    send(harness, body_frames(3, body_id=9, seed=10), edit=poison)

    def body_9_warnings():
        return [line for line in log_path.read_text().splitlines() if 'body 9: invalid' in line]

    assert wait_for(lambda: len(body_9_warnings()) >= 2, timeout=5.0), log_path.read_text()
    first, summary = body_9_warnings()[:2]
    assert 'more like this' not in first
    assert summary.endswith('(1 more like this since the last report)'), summary
    assert process.poll() is None


def test_two_sources_on_one_body_are_a_throttled_warning_not_a_line_per_frame(graph):
    harness, process, log_path = graph
    # The same body from two sources whose clocks are a day apart: the node resets it at
    # every switch of time base.
    here = body_frames(30, body_id=12, seed=13)
    elsewhere = body_frames(30, body_id=12, seed=13, start_time=time.time() - 86400.0)
    send(harness, [frame for pair in zip(here, elsewhere) for frame in pair])
    assert wait_for(lambda: 'body 12: dropped' in log_path.read_text(), timeout=10.0)
    resets = [line for line in log_path.read_text().splitlines()
              if 'body 12: gap_reset' in line]
    assert resets and all(line.startswith('[WARN]') for line in resets), resets
    # 60 frames in 2 s under warn_period 0.5 s: a handful of lines, the rest counted.
    assert len(resets) <= 6 and any('more like this' in line for line in resets), resets
    assert process.poll() is None
