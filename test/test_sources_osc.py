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

"""The osc source (KinectV2-OSC) over loopback, and orientations derived from positions."""

import socket
import time

from finger_synth.sensor.kinect import BONE_CHILD, JOINT_INDEX, JOINTS, N_JOINTS, TrackingState
from finger_synth.sources.orientation import body_axes, orientations_from_positions
from finger_synth.sources.osc import OscSource

import numpy as np
import pytest
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder
from pythonosc.udp_client import SimpleUDPClient
from scipy.spatial.transform import Rotation
from source_test_support import poll_frames


class FakeClock:
    def __init__(self):
        self.now = 50.0

    def __call__(self):
        return self.now


def standing_pose():
    """Return a performer 2 m in front of the sensor, facing it, arms hanging (camera space)."""
    # Camera x is the sensor's left = the performer's right when they face the sensor.
    p = {'SpineBase': (0, 0.0, 2), 'SpineMid': (0, 0.3, 2), 'SpineShoulder': (0, 0.55, 2),
         'Neck': (0, 0.62, 2), 'Head': (0, 0.75, 2),
         'ShoulderLeft': (-0.2, 0.5, 2), 'ElbowLeft': (-0.22, 0.22, 2),
         'WristLeft': (-0.22, -0.03, 1.95), 'HandLeft': (-0.22, -0.1, 1.95),
         'HandTipLeft': (-0.22, -0.17, 1.95), 'ThumbLeft': (-0.22, -0.08, 1.9),
         'ShoulderRight': (0.2, 0.5, 2), 'ElbowRight': (0.22, 0.22, 2),
         'WristRight': (0.22, -0.03, 1.95), 'HandRight': (0.22, -0.1, 1.95),
         'HandTipRight': (0.22, -0.17, 1.95), 'ThumbRight': (0.22, -0.08, 1.9),
         'HipLeft': (-0.1, -0.05, 2), 'KneeLeft': (-0.1, -0.5, 2),
         'AnkleLeft': (-0.1, -0.9, 2), 'FootLeft': (-0.1, -0.95, 1.9),
         'HipRight': (0.1, -0.05, 2), 'KneeRight': (0.1, -0.5, 2),
         'AnkleRight': (0.1, -0.9, 2), 'FootRight': (0.1, -0.95, 1.9)}
    return np.array([p[name] for name in JOINTS], dtype=float)


def send_body(client, tracking_id, positions, states=None, skip=()):
    for j, name in enumerate(JOINTS):
        if name in skip:
            continue
        state = 'Tracked' if states is None else states[j]
        client.send_message(f'/bodies/{tracking_id}/joints/{name}',
                            [float(v) for v in positions[j]] + [state])
    client.send_message(f'/bodies/{tracking_id}/hands/Left', ['Open', 'High'])


def test_kinectv2_osc_bodies_arrive_as_frames_with_small_ids():
    pose = standing_pose()
    with OscSource(port=0, throttle_period=60.0) as source:
        host, port = source.address
        client = SimpleUDPClient(host, port)
        states = ['Tracked'] * N_JOINTS
        states[JOINT_INDEX['HandTipRight']] = 'Inferred'
        states[JOINT_INDEX['FootLeft']] = 'NotTracked'
        send_body(client, '72057594037928140', pose, states)
        send_body(client, '72057594037928999', pose + [1.0, 0, 0])
        frames = poll_frames(source, 2)
    assert [f.body_id for f in frames] == [1, 2]
    first = frames[0]
    assert np.isnan(first.time) and source.time_base == 'none'
    np.testing.assert_allclose(first.positions[JOINT_INDEX['WristRight']], pose[10], atol=1e-6)
    assert first.tracking[JOINT_INDEX['HandTipRight']] == TrackingState.INFERRED
    assert first.tracking[JOINT_INDEX['FootLeft']] == TrackingState.NOT_TRACKED
    assert np.isnan(first.positions[JOINT_INDEX['FootLeft']]).all()
    np.testing.assert_allclose(frames[1].positions[0], pose[0] + [1.0, 0, 0], atol=1e-6)
    assert source.throttle.dropped == 0  # hand messages are valid, just unused


def test_bundles_are_unpacked_and_malformed_packets_are_counted_not_fatal():
    pose = standing_pose()
    warnings = []
    with OscSource(port=0, warn=warnings.append, throttle_period=60.0) as source:
        host, port = source.address
        raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            raw.sendto(b'\x00\x01garbage', (host, port))
            bundle = OscBundleBuilder(IMMEDIATELY)
            for j, name in enumerate(JOINTS):
                message = OscMessageBuilder(f'/bodies/7/joints/{name}')
                for v in pose[j]:
                    message.add_arg(float(v))
                message.add_arg('Tracked')
                bundle.add_content(message.build())
            raw.sendto(bundle.build().dgram, (host, port))
            client = SimpleUDPClient(host, port)
            client.send_message('/bodies/7/joints/WristRight', [1.0, 2.0])
            client.send_message('/bodies/7/joints/Tail', [1.0, 2.0, 3.0, 'Tracked'])
            client.send_message('/bodies/7/joints/WristRight', [1.0, 2.0, 3.0, 'Sure'])
            client.send_message('/bodies/7/joints/WristRight', [1.0, 2.0, 1e9, 'Tracked'])
            client.send_message('/skeleton/7', [1.0])
            frames = poll_frames(source, 1)
            deadline = time.monotonic() + 2.0
            while source.throttle.dropped < 6 and time.monotonic() < deadline:
                time.sleep(0.01)
        finally:
            raw.close()
    assert len(frames) == 1 and frames[0].body_id == 1
    assert source.throttle.dropped == 6
    assert len(warnings) == 1  # throttled to one report per period


def test_partial_frames_are_handed_on_after_the_timeout_and_silent_bodies_freed():
    clock = FakeClock()
    source = OscSource(port=0, frame_timeout=0.1, body_timeout=1.0, max_bodies=1, clock=clock)
    pose = standing_pose()
    for name in ('SpineBase', 'WristRight'):
        j = JOINT_INDEX[name]
        source._handle_message(f'/bodies/1/joints/{name}', list(pose[j]) + ['Tracked'])
    assert source.poll() == []
    assert 'more than 1 bodies' in source._handle_message(
        '/bodies/2/joints/SpineBase', [0.0, 0.0, 2.0, 'Tracked'])
    clock.now += 0.2
    (frame,) = source.poll()
    assert int((frame.tracking == TrackingState.TRACKED).sum()) == 2
    # A repeated joint starts the next frame.
    source._handle_message('/bodies/1/joints/SpineBase', [0.0, 0.0, 2.0, 'Tracked'])
    source._handle_message('/bodies/1/joints/SpineBase', [0.0, 0.1, 2.0, 'Tracked'])
    assert len(source.poll()) == 1
    clock.now += 2.0
    source.poll()
    assert source._handle_message('/bodies/2/joints/SpineBase',
                                  [0.0, 0.0, 2.0, 'Tracked']) is None


def test_derived_orientations_follow_the_sensor_convention():
    pose = standing_pose()
    tracking = np.full(N_JOINTS, TrackingState.TRACKED, dtype=np.int8)
    quats = orientations_from_positions(pose, tracking)
    for j in range(N_JOINTS):
        if BONE_CHILD[j] < 0:
            assert np.isnan(quats[j]).all()
            continue
        axes = Rotation.from_quat(quats[j]).as_matrix()
        bone = pose[BONE_CHILD[j]] - pose[j]
        np.testing.assert_allclose(axes[:, 1], bone / np.linalg.norm(bone), atol=1e-9)
        assert np.isclose(np.linalg.det(axes), 1.0)
    forward, up = body_axes(pose, tracking > 0)
    np.testing.assert_allclose(forward, [0, 0, -1], atol=1e-9)  # toward the sensor
    np.testing.assert_allclose(up, [0, 1, 0], atol=1e-9)
    # Hanging upper arm: its normal is the body's forward direction.
    shoulder = Rotation.from_quat(quats[JOINT_INDEX['ShoulderLeft']]).as_matrix()
    assert shoulder[:, 2] @ forward > 0.99
    # Wrist: the thumb sits on the side the normal (turned by THUMB_TWIST) points to.
    wrist = Rotation.from_quat(quats[JOINT_INDEX['WristRight']]).as_matrix()
    thumb = pose[JOINT_INDEX['ThumbRight']] - pose[JOINT_INDEX['WristRight']]
    assert thumb @ wrist[:, 2] > 0


@pytest.mark.parametrize('missing', ['ThumbRight', 'ShoulderLeft'])
def test_derived_orientations_survive_missing_joints(missing):
    pose = standing_pose()
    tracking = np.full(N_JOINTS, TrackingState.TRACKED, dtype=np.int8)
    tracking[JOINT_INDEX[missing]] = TrackingState.NOT_TRACKED
    pose[JOINT_INDEX[missing]] = np.nan
    quats = orientations_from_positions(pose, tracking)
    assert np.isfinite(quats[JOINT_INDEX['WristRight']]).all()
    assert np.isnan(quats[JOINT_INDEX[missing]]).all()
