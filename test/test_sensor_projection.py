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

"""Projection of mocap onto the Kinect v2 layout: placement, bone frames, no finger leak."""

from finger_synth.corpus.generator import generate_take, TakeSpec
from finger_synth.motion.bvh import Motion
from finger_synth.motion.kinematics import forward_kinematics
from finger_synth.motion.mapping import FINGER_ROLES, resolve_mapping
from finger_synth.motion.reference_rig import reference_skeleton
from finger_synth.motion.resample import resample
from finger_synth.sensor.kinect import BONE_CHILD, HAS_ORIENTATION, JOINT_INDEX, TrackingState
from finger_synth.sensor.projection import CameraPose, project_to_sensor
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

J = JOINT_INDEX


def _still(skeleton, n_frames=2):
    rotations = np.zeros((n_frames, skeleton.n_joints, 4))
    rotations[..., 3] = 1.0
    root = np.tile(skeleton.offsets[0], (n_frames, 1))
    return Motion.from_local(skeleton, 1 / 30, rotations, root)


@pytest.fixture(scope='module')
def take():
    motion, _, _ = generate_take(TakeSpec('rep01', 'protocol', 0), seed=5)
    motion = resample(motion, 30.0)
    return motion, resolve_mapping('vicon', motion.skeleton)


def test_rest_pose_lands_in_front_of_the_sensor_facing_it():
    skeleton = reference_skeleton('vicon')
    mapping = resolve_mapping(None, skeleton)
    camera = CameraPose(distance=2.5, height=0.8)
    sensor = project_to_sensor(_still(skeleton), mapping, camera)
    p = sensor.positions[0]
    hips_height = skeleton.offsets[0][1]
    np.testing.assert_allclose(p[J['SpineBase']], [0.0, hips_height - 0.8, 2.5], atol=1e-9)
    # Facing the sensor, the performer's left is on the sensor's right (camera -x).
    assert p[J['WristLeft'], 0] < -0.5 and p[J['WristRight'], 0] > 0.5
    assert p[J['Head'], 1] > p[J['Neck'], 1] > p[J['SpineShoulder'], 1] > p[J['SpineMid'], 1]
    # Thumbs point forward in the rest pose, so toward the sensor (smaller z).
    assert p[J['ThumbLeft'], 2] < p[J['WristLeft'], 2]
    assert (sensor.tracking == TrackingState.TRACKED).all()


def test_spine_mid_lies_half_way_along_the_spine_chain():
    skeleton = reference_skeleton('vicon')
    sensor = project_to_sensor(_still(skeleton), resolve_mapping(None, skeleton))
    p = sensor.positions[0]
    base, mid, top = p[J['SpineBase'], 1], p[J['SpineMid'], 1], p[J['SpineShoulder'], 1]
    assert mid == pytest.approx(0.5 * (base + top))


def test_bone_frames_point_y_to_the_child_and_are_orthonormal(take):
    motion, mapping = take
    sensor = project_to_sensor(motion, mapping)
    quats = sensor.orientations
    assert np.isnan(quats[:, ~HAS_ORIENTATION]).all()
    assert np.isfinite(quats[:, HAS_ORIENTATION]).all()
    for j in np.flatnonzero(HAS_ORIENTATION):
        bone = sensor.positions[:, BONE_CHILD[j]] - sensor.positions[:, j]
        bone /= np.linalg.norm(bone, axis=1, keepdims=True)
        y_axis = Rotation.from_quat(quats[:, j]).apply([0.0, 1.0, 0.0])
        np.testing.assert_allclose(y_axis, bone, atol=1e-9)


def test_bone_normal_turns_with_the_segment_twist():
    skeleton = reference_skeleton('vicon')
    mapping = resolve_mapping(None, skeleton)
    motion = _still(skeleton)
    rotations = motion.local_rotations()
    forearm = skeleton.index('RightForeArm')
    # Twist the forearm 40 degrees about its own bone (the rest forearm lies along -x).
    rotations[1, forearm] = Rotation.from_rotvec([np.radians(40), 0.0, 0.0]).as_quat()
    twisted = Motion.from_local(skeleton, 1 / 30, rotations, motion.root_positions())
    sensor = project_to_sensor(twisted, mapping)
    before, after = (Rotation.from_quat(sensor.orientations[i, J['ElbowRight']])
                     for i in (0, 1))
    relative = before.inv() * after
    # Same bone direction, the frame turned by 40 degrees about its own y axis.
    np.testing.assert_allclose(np.abs(relative.as_rotvec()), [0.0, np.radians(40), 0.0],
                               atol=1e-9)


def test_finger_rotations_leave_every_sensor_joint_unchanged(take):
    motion, mapping = take
    rng = np.random.default_rng(11)
    rotations = motion.local_rotations()
    fingers = [mapping.index_of(role) for role in FINGER_ROLES]
    rotations[:, fingers] = Rotation.random(
        motion.n_frames * len(fingers), random_state=rng).as_quat().reshape(
            motion.n_frames, len(fingers), 4)
    scrambled = Motion.from_local(motion.skeleton, motion.frame_time, rotations,
                                  motion.root_positions())
    a = project_to_sensor(motion, mapping)
    b = project_to_sensor(scrambled, mapping)
    # The fingers did move...
    pa, _ = forward_kinematics(motion)
    pb, _ = forward_kinematics(scrambled)
    tip = mapping.index_of('index3_r')
    assert np.abs(pa[:, tip] - pb[:, tip]).max() > 0.02
    # ... and the sensor saw nothing of it.
    np.testing.assert_allclose(b.positions, a.positions, atol=1e-9)
    np.testing.assert_allclose(np.abs(np.sum(a.orientations * b.orientations, axis=2))[
        :, HAS_ORIENTATION], 1.0, atol=1e-9)


def test_hand_joints_follow_the_wrist_rotation():
    skeleton = reference_skeleton('vicon')
    mapping = resolve_mapping(None, skeleton)
    motion = _still(skeleton)
    rotations = motion.local_rotations()
    rotations[1, skeleton.index('LeftHand')] = Rotation.from_rotvec([0, 0, -0.8]).as_quat()
    bent = Motion.from_local(skeleton, 1 / 30, rotations, motion.root_positions())
    p = project_to_sensor(bent, mapping).positions
    for name in ('HandLeft', 'HandTipLeft', 'ThumbLeft'):
        assert np.linalg.norm(p[1, J[name]] - p[0, J[name]]) > 0.02
        # A rigid palm: distances to the wrist do not change.
        assert np.linalg.norm(p[1, J[name]] - p[1, J['WristLeft']]) == pytest.approx(
            np.linalg.norm(p[0, J[name]] - p[0, J['WristLeft']]))


def test_rig_without_legs_reports_them_not_tracked():
    skeleton = reference_skeleton('vicon', legs=False)
    sensor = project_to_sensor(_still(skeleton), resolve_mapping(None, skeleton))
    legs = [J[n] for n in ('HipLeft', 'KneeLeft', 'AnkleLeft', 'FootLeft', 'HipRight',
                           'KneeRight', 'AnkleRight', 'FootRight')]
    assert (sensor.tracking[:, legs] == TrackingState.NOT_TRACKED).all()
    assert np.isnan(sensor.positions[:, legs]).all()
    assert np.isnan(sensor.orientations[:, legs]).all()
    assert (np.delete(sensor.tracking, legs, axis=1) == TrackingState.TRACKED).all()


def test_mixamo_rig_projects_like_the_vicon_rig():
    vicon = reference_skeleton('vicon')
    mixamo = reference_skeleton('mixamo')
    a = project_to_sensor(_still(vicon), resolve_mapping(None, vicon))
    b = project_to_sensor(_still(mixamo), resolve_mapping(None, mixamo))
    np.testing.assert_allclose(a.positions, b.positions, atol=1e-9)


def test_camera_yaw_and_distance_keep_the_body_rigid(take):
    motion, mapping = take
    a = project_to_sensor(motion, mapping, CameraPose())
    b = project_to_sensor(motion, mapping, CameraPose(distance=3.0, yaw=0.5, pitch=0.1))
    spans_a = np.linalg.norm(a.positions - a.positions[:, :1], axis=2)
    spans_b = np.linalg.norm(b.positions - b.positions[:, :1], axis=2)
    np.testing.assert_allclose(spans_a, spans_b, atol=1e-9)
    assert np.linalg.norm(b.positions[0, J['SpineBase']]) > np.linalg.norm(
        a.positions[0, J['SpineBase']])


def test_output_times_follow_the_motion(take):
    motion, mapping = take
    sensor = project_to_sensor(motion, mapping)
    assert len(sensor) == motion.n_frames
    np.testing.assert_allclose(sensor.times, np.arange(motion.n_frames) / 30.0)
