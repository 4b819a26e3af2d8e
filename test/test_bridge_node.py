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
kinect_bridge on the real middleware: every source delivers bodies to /tf, bad input is survived.

The bridge runs in-process with its own rclpy context and executor; a second node in the same
context subscribes like tf2 and RViz would, so messages cross Fast DDS.
"""

import json
import socket
import time

from diagnostic_msgs.msg import DiagnosticArray
from finger_synth.corpus.generator import generate_take, TakeSpec
from finger_synth.motion.bvh_writer import write_bvh
from finger_synth.nodes.kinect_bridge import KinectBridge, main, PARAMETERS
from finger_synth.nodes.runtime import StartupError
from finger_synth.nodes.tf_qos import TF_QOS, TF_STATIC_QOS
from finger_synth.sensor.kinect import JOINT_INDEX, JOINTS, N_JOINTS, SensorFrame, TrackingState
from finger_synth.sensor.tf_layout import frame_from_transforms, tracking_from_key_values
from finger_synth.sources.azure_kinect import K4ABT_JOINTS
from finger_synth.sources.file_source import write_skeleton_stream
import numpy as np
import pytest
from pythonosc.udp_client import SimpleUDPClient
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

pytestmark = pytest.mark.ros


def free_port(kind=socket.SOCK_DGRAM):
    with socket.socket(socket.AF_INET, kind) as sock:
        sock.bind(('127.0.0.1', 0))
        return sock.getsockname()[1]


def standing_frame(t, body_id=1, x=0.0):
    rng = np.random.default_rng(body_id)
    positions = rng.uniform(-0.5, 0.5, size=(N_JOINTS, 3)) + [x, 0.0, 2.0]
    tracking = np.full(N_JOINTS, TrackingState.TRACKED, dtype=np.int8)
    tracking[JOINT_INDEX['FootRight']] = TrackingState.NOT_TRACKED
    tracking[JOINT_INDEX['ElbowLeft']] = TrackingState.INFERRED
    positions[JOINT_INDEX['FootRight']] = np.nan
    return SensorFrame(t, positions, np.full((N_JOINTS, 4), np.nan), tracking, body_id)


class Graph:
    """A bridge and a listener node in one private context."""

    def __init__(self, **parameters):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        overrides = [Parameter(k, value=v) for k, v in parameters.items()]
        self.bridge = None
        self.listener = rclpy.create_node('bridge_test_listener', context=self.context)
        self.tf, self.static, self.tracking, self.markers = [], [], [], []
        self.listener.create_subscription(TFMessage, '/tf', self.tf.append, TF_QOS)
        self.listener.create_subscription(TFMessage, '/tf_static', self.static.append,
                                          TF_STATIC_QOS)
        self.listener.create_subscription(DiagnosticArray, 'body_tracking',
                                          self.tracking.append, 10)
        self.listener.create_subscription(MarkerArray, 'skeleton_markers',
                                          self.markers.append, 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.listener)
        try:
            self.bridge = KinectBridge(context=self.context, parameter_overrides=overrides)
        except BaseException:
            self.close()
            raise
        self.executor.add_node(self.bridge)

    def spin_until(self, condition, timeout=10.0):
        deadline = time.monotonic() + timeout
        while not condition() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        return condition()

    def children(self, body_id):
        return {t.child_frame_id for msg in self.tf for t in msg.transforms
                if t.child_frame_id.endswith(f'_{body_id}')}

    def close(self):
        if self.bridge is not None:
            self.bridge.destroy_node()
        self.listener.destroy_node()
        self.executor.shutdown()
        rclpy.shutdown(context=self.context)


def plain(msg):
    return [(t.header.frame_id, t.child_frame_id,
             np.array([t.transform.translation.x, t.transform.translation.y,
                       t.transform.translation.z]),
             np.array([t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
                       t.transform.rotation.w])) for t in msg.transforms]


def stamp_s(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def test_file_source_publishes_tf_tracking_markers_and_static_mounts(tmp_path):
    groups = [[standing_frame(5.0 + k / 30, 1), standing_frame(5.0 + k / 30, 2, 1.0)]
              for k in range(12)]
    path = write_skeleton_stream(tmp_path / 'two.jsonl', groups)
    # Looping, so that frames keep coming while discovery matches the listener.
    graph = Graph(source='file', file_path=str(path), loop=True, mount_parent_frame='world',
                  mount_xyz=[0.5, 0.0, 1.2], hand_body_ids=[1, 2])
    try:
        assert graph.spin_until(lambda: len(graph.tf) >= 12 and len(graph.tracking) >= 24
                                and graph.static and graph.markers)
        first = graph.tf[0]
        # One TFMessage per sensor frame holding both bodies, every transform with one stamp.
        assert len({stamp_s(t.header.stamp) for t in first.transforms}) == 1
        assert len(first.transforms) == 2 * (N_JOINTS - 1)
        assert {t.child_frame_id.rpartition('_')[2] for t in first.transforms} == {'1', '2'}
        assert 'foot_right_1' not in graph.children(1) and 'wrist_right_2' in graph.children(2)
        # The sensor clock keeps the file's spacing (30 Hz) on ROS time, but where its first
        # second settles a late anchor on an earlier arrival (SensorClock): then a stamp
        # comes more than a millisecond early, never late.
        body1 = [stamp_s(m.transforms[0].header.stamp) for m in graph.tf
                 if m.transforms[0].child_frame_id.endswith('_1')]
        spacing = np.diff(body1)
        # The file keeps microseconds: rounded times (and a loop's restart) differ from 1/30
        # by a microsecond or two.
        exact = np.abs(spacing - 1 / 30) < 5e-6
        assert exact.sum() >= len(spacing) - 3, spacing
        assert np.all((spacing[~exact] < 1 / 30 - 1e-3) & (spacing[~exact] > 0)), spacing
        assert abs(body1[0] - time.time()) < 30.0
        # Tracking stays one message per body, stamped as the TF of its sensor frame.
        assert [m.status[0].name for m in graph.tracking[:2]] == ['body_1', 'body_2']
        # The inverse layout gives the file's body back, tracking states included.
        status = next(s for msg in graph.tracking for s in msg.status if s.name == 'body_2')
        states = tracking_from_key_values([(kv.key, kv.value) for kv in status.values])
        body2 = [t for t in plain(first) if t[1].endswith('_2')]
        back = frame_from_transforms(body2, 2, 'kinect_sensor', tracking=states)
        original = groups[0][1]
        present = original.tracking != TrackingState.NOT_TRACKED
        np.testing.assert_allclose(back.positions[present], original.positions[present],
                                   atol=1e-4)
        np.testing.assert_array_equal(back.tracking, original.tracking)
        tf_stamps = {stamp_s(m.transforms[0].header.stamp) for m in graph.tf}
        assert {stamp_s(m.header.stamp) for m in graph.tracking} & tf_stamps
        statics = {(t.header.frame_id, t.child_frame_id): t for t in graph.static[-1].transforms}
        mount = statics[('world', 'kinect_sensor')]
        assert (mount.transform.translation.x, mount.transform.translation.z) == (0.5, 1.2)
        for k in (1, 2):
            assert ('wrist_left_%d' % k, 'body_%d/lh_mount' % k) in statics
            assert ('kinect_sensor', 'body_%d/hands_root' % k) in statics
        kinds = {(m.ns, m.type) for msg in graph.markers for m in msg.markers}
        assert kinds == {('bones', Marker.LINE_LIST), ('joints', Marker.SPHERE_LIST)}
        spheres = next(m for msg in graph.markers for m in msg.markers if m.ns == 'joints')
        assert len(spheres.points) == N_JOINTS - 1 and spheres.header.frame_id == 'kinect_sensor'
    finally:
        graph.close()


def test_simulated_source_streams_several_bodies(tmp_path):
    motion, _, _ = generate_take(TakeSpec('t', 'freeform', 0, n_gestures=1), seed=3, fps=60)
    write_bvh(motion, tmp_path / 'take.bvh')
    graph = Graph(source='simulated', bvh_path=str(tmp_path / 'take.bvh'), sim_bodies=2,
                  sim_noise=False)
    try:
        assert graph.spin_until(lambda: graph.children(1) and graph.children(2)
                                and len(graph.tf) >= 10)
        assert 'wrist_right_1' in graph.children(1) and 'elbow_left_2' in graph.children(2)
    finally:
        graph.close()


def test_json_stream_delivers_a_body_and_survives_garbage():
    port = free_port()
    graph = Graph(source='json_stream', protocol='udp', port=port, warn_period=60.0)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        message = {'t': 100.0, 'bodies': [{'id': 4, 'joints': {
            name: {'p': [0.1 * j, 0.0, 2.0], 's': 'Tracked'} for j, name in enumerate(JOINTS)}}]}
        for payload in (b'garbage', b'{"bodies": 3}', b'\xff' * 70000,
                        json.dumps(message).encode()):
            try:
                sender.sendto(payload, ('127.0.0.1', port))
            except OSError:
                pass  # the oversized datagram may be refused by the kernel already
        assert graph.spin_until(lambda: 'wrist_right_4' in graph.children(4))
        assert graph.bridge.dropped >= 2
        msg = next(m for m in graph.tf if m.transforms[0].child_frame_id.endswith('_4'))
        wrist = next(t for t in msg.transforms if t.child_frame_id == 'wrist_right_4')
        # Camera x (0.1 * joint index) becomes ROS y; camera z becomes ROS x.
        assert wrist.transform.translation.x == pytest.approx(2.0)
        assert wrist.transform.translation.y == pytest.approx(0.1 * JOINT_INDEX['WristRight'])
    finally:
        sender.close()
        graph.close()


def test_osc_delivers_a_body():
    port = free_port()
    graph = Graph(source='osc', port=port)
    try:
        client = SimpleUDPClient('127.0.0.1', port)
        for j, name in enumerate(JOINTS):
            client.send_message(f'/bodies/123456789/joints/{name}',
                                [0.01 * j, 0.1, 2.0, 'Inferred' if j == 5 else 'Tracked'])
        client.send_message('/bodies/123456789/joints/Nope', [1, 2])
        assert graph.spin_until(lambda: 'wrist_right_1' in graph.children(1)
                                and graph.tracking)
        values = {kv.key: kv.value for kv in graph.tracking[0].status[0].values}
        assert values['elbow_left'] == 'inferred' and values['wrist_right'] == 'tracked'
    finally:
        graph.close()


def test_azure_kinect_markers_deliver_bodies_with_the_driver_stamp():
    graph = Graph(source='azure_kinect')
    try:
        publisher = graph.listener.create_publisher(MarkerArray, 'body_tracking_data', 10)
        msg = MarkerArray()
        for j in range(len(K4ABT_JOINTS)):
            marker = Marker(id=7 * 100 + j, action=Marker.ADD, type=Marker.SPHERE)
            marker.header.frame_id = 'depth_camera_link'
            marker.header.stamp.sec, marker.header.stamp.nanosec = 1234, 500_000_000
            marker.pose.position.x, marker.pose.position.z = 0.01 * j, 2.0
            msg.markers.append(marker)
        bad = MarkerArray(markers=[Marker(id=99999999, action=Marker.ADD)])
        bad.markers[0].header.frame_id = 'depth_camera_link'

        def sent():
            publisher.publish(bad)
            publisher.publish(msg)
            return 'wrist_left_7' in graph.children(7)
        assert graph.spin_until(sent)
        tf = next(m for m in graph.tf if m.transforms[0].child_frame_id.endswith('_7'))
        assert stamp_s(tf.transforms[0].header.stamp) == pytest.approx(1234.5)
    finally:
        graph.close()


def test_bad_parameters_and_sources_fail_at_start_with_the_reason(tmp_path):
    with pytest.raises(StartupError, match='source'):
        Graph(source='kinect_v1')
    with pytest.raises(StartupError, match='missing.jsonl'):
        Graph(source='file', file_path=str(tmp_path / 'missing.jsonl'))
    with pytest.raises(StartupError, match='mount_xyz'):
        Graph(mount_xyz=[0.0, 1.0])
    assert main(['--ros-args', '-p', 'source:=nope']) == 1


def test_parameter_table_declares_every_parameter_with_a_description():
    assert all(isinstance(desc, str) and desc for _, desc in PARAMETERS.values())
