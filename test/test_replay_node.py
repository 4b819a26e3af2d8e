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
The replay console script over real DDS: what arrives is the bag's content, in order.

replay runs as a separate process (inheriting conftest's ROS_DOMAIN_ID and localhost
discovery); the test subscribes in-process and compares what it receives with the bag.
"""

import os
import re
import signal
import subprocess
import sys
import time

from finger_synth.bags.reader import read_bag
from finger_synth.bags.writer import BagRecorder
import numpy as np
import pytest
import rclpy
import rclpy.executors
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

pytestmark = pytest.mark.ros

START = 1_767_225_600 * 10**9
PERIOD = 33_333_333
N_FRAMES = 30


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('replay') / 'take'
    rng = np.random.default_rng(3)
    with BagRecorder(path, 'mcap') as recorder:
        recorder.write_tf(START, [('world', 'kinect_sensor', [0.0, 0.0, 1.0], [0, 0, 0, 1])],
                          static=True)
        for i in range(N_FRAMES):
            stamp = START + i * PERIOD
            recorder.write_tf(stamp, [('kinect_sensor', 'wrist_right_1', rng.normal(size=3),
                                       [0.0, 0.0, 0.0, 1.0])])
            recorder.write_joint_state('/finger_joint_states_ground_truth', stamp,
                                       ['rh_index_pip'], [float(i)])
    return path


def _replay(bag, *options):
    # The replay sees our subscriptions matched before our side has matched its publishers;
    # 0.3 s of delay after that lost the first 6 of 30 frames once in CI under load.
    return subprocess.Popen(
        [sys.executable, '-m', 'finger_synth.nodes.replay', str(bag), '--delay', '1.0',
         '--wait-for-subscribers', '20',
         *options], env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True)


class _Listener:
    def __init__(self, context):
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from tf2_msgs.msg import TFMessage
        self.node = rclpy.create_node('replay_listener', context=context)
        self.order = []
        self.tf, self.static, self.joints, self.clock = [], [], [], []
        self.node.create_subscription(TFMessage, '/tf', self._on('tf'), 100)
        self.node.create_subscription(JointState, '/finger_joint_states_ground_truth',
                                      self._on('joints'), 100)
        self.node.create_subscription(Clock, '/clock', self._on('clock'), 100)
        self.latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                                  reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(TFMessage, '/tf_static', self._on('static'),
                                      self.latched)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def _on(self, name):
        def callback(message):
            getattr(self, name).append(message)
            self.order.append(name)
        return callback

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()

    def spin_until(self, done, timeout):
        deadline = time.monotonic() + timeout
        while not done() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)


def _stamp(message):
    return message.sec * 10**9 + message.nanosec


@pytest.fixture
def listener(context):
    """
    Yield a listener node, destroyed after the test.

    A listener left alive keeps its subscriptions in the graph after its test: a later test's
    replay counted them as its subscribers and played before it had discovered that test's
    own listener, which then received nothing (seen in CI, 0 of 30 frames).
    """
    listener = _Listener(context)
    yield listener
    listener.close()


def _play_to_the_end(bag, listener, *options):
    """Replay ``bag`` once while ``listener`` records it; return the listener."""
    process = _replay(bag, *options)
    # Under load the replay may take 20 s to see our subscriptions and 10 more to see its
    # last samples acknowledged; a listener that stopped spinning first would see nothing.
    listener.spin_until(lambda: process.poll() is not None, 90.0)
    listener.spin_until(lambda: False, 0.5)
    if process.poll() is None:
        process.kill()
    listener.output = process.communicate()[0]
    assert process.returncode == 0, listener.output
    return listener


def test_replay_with_offset_and_rate_delivers_the_bag_tail_with_clock(bag, listener):
    _play_to_the_end(bag, listener, '--rate', '2.0', '--start-offset', '0.5')
    expected = [m for m in read_bag(bag, ['/tf'])
                if m.log_time_ns >= START + 500_000_000]
    first = -(-500_000_000 // PERIOD)  # first frame at or after the offset
    assert len(listener.tf) == len(expected) == N_FRAMES - first, listener.output
    for got, want in zip(listener.tf, expected):
        want = want.decode().transforms[0]
        got = got.transforms[0]
        assert _stamp(got.header.stamp) == _stamp(want.header.stamp)
        assert got.transform.translation.x == want.transform.translation.x
    assert [j.position[0] for j in listener.joints] == [float(i) for i in range(first, N_FRAMES)]
    # /tf_static despite the offset, and before any data.
    assert len(listener.static) == 1
    assert listener.static[0].transforms[0].child_frame_id == 'kinect_sensor'
    assert listener.order.index('static') < listener.order.index('tf')
    clock = [_stamp(c.clock) for c in listener.clock]
    assert clock == sorted(clock)
    assert clock[0] >= START + 500_000_000 and clock[-1] >= START + 29 * PERIOD


def test_late_joiner_gets_latched_tf_static_while_looping(bag, listener):
    from tf2_msgs.msg import TFMessage
    process = _replay(bag, '--loop', '--rate', '4.0')
    try:
        # Two passes of the 1 s bag at rate 4 show the loop; then a late subscriber joins.
        listener.spin_until(lambda: len(listener.tf) >= 2 * N_FRAMES + 5, 30.0)
        assert process.poll() is None
        assert len(listener.tf) >= 2 * N_FRAMES + 5
        stamps = [_stamp(m.transforms[0].header.stamp) for m in listener.tf]
        assert min(b - a for a, b in zip(stamps, stamps[1:])) < 0, 'no loop seen'
        late = []
        listener.node.create_subscription(TFMessage, '/tf_static', late.append,
                                          listener.latched)
        listener.spin_until(lambda: late, 10.0)
        assert len(late) == 1 and late[0].transforms[0].header.frame_id == 'world'
        assert len(listener.static) == 1
    finally:
        process.terminate()
        process.wait(timeout=10)


def test_missing_bag_exits_non_zero_with_message(tmp_path):
    result = subprocess.run([sys.executable, '-m', 'finger_synth.nodes.replay',
                             str(tmp_path / 'nope')], env=dict(os.environ),
                            capture_output=True, text=True, timeout=60)
    assert result.returncode != 0
    assert 'nope: no such directory' in result.stderr


def test_topics_the_bag_lacks_are_refused_naming_the_bag_topics(bag):
    result = subprocess.run([sys.executable, '-m', 'finger_synth.nodes.replay', str(bag),
                             '--topics', '/tf', '/nope'], env=dict(os.environ),
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1, result.stderr
    assert 'Traceback' not in result.stderr
    fatal = [line for line in result.stderr.splitlines() if '[FATAL]' in line]
    assert len(fatal) == 1 and 'no topic /nope in the bag' in fatal[0], result.stderr
    assert ('/finger_joint_states_ground_truth, /tf, /tf_static' in fatal[0]), fatal[0]


@pytest.mark.parametrize('options, fatal', [
    (['--start-offset', '100'], 'start_offset 100 s is at or past the end of the bag, which '
                                f'lasts {29 * PERIOD / 1e9:g} s'),
    (['--start-offset', '-1'], 'start_offset must be finite and >= 0 s, got -1'),
    (['--rate', '-2'], 'rate must be finite and > 0, got -2'),
    (['--clock-rate', '-1'], 'clock_rate must be finite and >= 0 Hz, got -1'),
    (['--delay', '-1'], 'delay must be finite and >= 0 s, got -1'),
    (['--wait-for-subscribers', '-1'], 'wait_for_subscribers must be finite and >= 0 s, got -1'),
    (['--ros-args', '-p', 'delay:=-0.5'], 'delay must be finite and >= 0 s, got -0.5'),
    (['--start-offset', 'inf'], 'start_offset must be finite and >= 0 s, got inf'),
    (['--clock-rate', 'inf'], 'clock_rate must be finite and >= 0 Hz, got inf'),
])
def test_settings_out_of_range_are_refused_at_start_up_naming_them(bag, options, fatal):
    result = subprocess.run([sys.executable, '-m', 'finger_synth.nodes.replay', str(bag),
                             *options], env=dict(os.environ), capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 1, result.stderr
    assert [line.split(']: ', 1)[-1] for line in result.stderr.splitlines()] == [fatal]


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_replay_stopped_mid_play_says_it_stopped_and_how_far_it_got(bag, tmp_path, sig):
    log = tmp_path / 'replay.log'
    with open(log, 'w') as output:
        # Rate 0.2: the 1 s bag takes 5 s, so the signal lands in the middle.
        process = subprocess.Popen([sys.executable, '-m', 'finger_synth.nodes.replay', str(bag),
                                    '--rate', '0.2', '--delay', '0'], env=dict(os.environ),
                                   stdout=output, stderr=subprocess.STDOUT)
        try:
            deadline = time.monotonic() + 60.0
            while 'per pass' not in log.read_text() and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(1.0)
            process.send_signal(sig)
            assert process.wait(timeout=30) == 0, log.read_text()
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
    last = log.read_text().splitlines()[-1]
    played = 1 + N_FRAMES * 2  # /tf_static, then /tf and the ground truth per frame
    assert re.search(rf'\]: stopped: \d+ of {played} messages published$', last), last


def test_a_replay_played_to_its_end_says_done(bag):
    result = subprocess.run([sys.executable, '-m', 'finger_synth.nodes.replay', str(bag),
                             '--rate', '10', '--delay', '0'], env=dict(os.environ),
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    last = result.stderr.splitlines()[-1]
    assert last.endswith(f']: done: {1 + N_FRAMES * 2} messages published'), result.stderr


def test_a_wait_that_runs_out_names_the_topics_nobody_subscribed_to(bag):
    # 'not every topic has a subscriber' left a user guessing which of the bag's five
    # topics the graph lacked (the markers and ground truth, which no node takes).
    result = subprocess.run([sys.executable, '-m', 'finger_synth.nodes.replay', str(bag),
                             '--rate', '10', '--delay', '0', '--wait-for-subscribers', '0.5'],
                            env=dict(os.environ), capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    warning = [line for line in result.stderr.splitlines() if '[WARN]' in line]
    assert len(warning) == 1, result.stderr
    assert re.search(r'\]: no subscriber after 0\.5 s on (/\w+, )*'
                     r'/finger_joint_states_ground_truth(, /\w+)*; playing anyway '
                     r'\(--topics plays only the topics named\)$', warning[0]), warning[0]


def test_topics_without_tf_static_play_no_tf_static(bag, listener):
    _play_to_the_end(bag, listener, '--rate', '2.0', '--topics', '/tf')
    assert len(listener.tf) == N_FRAMES, listener.output
    assert listener.static == [] and listener.joints == []


def test_a_remap_rule_moves_a_recorded_topic(bag, listener):
    # What bag_replay.launch.xml does with a bag that holds the node's recorded output.
    from sensor_msgs.msg import JointState
    moved = []
    listener.node.create_subscription(JointState, '/recorded_truth', moved.append, 100)
    _play_to_the_end(bag, listener, '--rate', '4.0', '--ros-args', '-r',
                     '/finger_joint_states_ground_truth:=/recorded_truth')
    assert [j.position[0] for j in moved] == [float(i) for i in range(N_FRAMES)], \
        listener.output
    assert listener.joints == [] and len(listener.tf) == N_FRAMES


def test_help_shows_the_bag_as_required_and_the_parameters():
    result = subprocess.run([sys.executable, '-m', 'finger_synth.nodes.replay', '--help'],
                            env=dict(os.environ), capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    usage = result.stdout.splitlines()[0]
    assert 'replay BAG ' in usage and '[bag]' not in usage and '[BAG]' not in usage
    assert '``' not in result.stdout
    assert 'wait_for_subscribers' in result.stdout and 'start_offset' in result.stdout
