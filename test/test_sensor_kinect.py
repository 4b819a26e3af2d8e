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

"""Kinect v2 joint set, tracking states, sensor containers and the camera -> REP 103 change."""

from finger_synth.sensor import kinect
from finger_synth.sensor.kinect import (camera_to_ros_positions, camera_to_ros_rotations,
                                        SensorFrame, SensorSkeleton, TrackingState)
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

# JointType values of the Kinect for Windows SDK 2.0 (Kinect.h), spelled out independently.
SDK_JOINT_TYPE = {
    'SpineBase': 0, 'SpineMid': 1, 'Neck': 2, 'Head': 3, 'ShoulderLeft': 4, 'ElbowLeft': 5,
    'WristLeft': 6, 'HandLeft': 7, 'ShoulderRight': 8, 'ElbowRight': 9, 'WristRight': 10,
    'HandRight': 11, 'HipLeft': 12, 'KneeLeft': 13, 'AnkleLeft': 14, 'FootLeft': 15,
    'HipRight': 16, 'KneeRight': 17, 'AnkleRight': 18, 'FootRight': 19, 'SpineShoulder': 20,
    'HandTipLeft': 21, 'ThumbLeft': 22, 'HandTipRight': 23, 'ThumbRight': 24,
}


def test_joint_order_matches_the_sdk_joint_type_values():
    assert len(kinect.JOINTS) == 25
    for name, value in SDK_JOINT_TYPE.items():
        assert kinect.JOINTS[value] == name
        assert kinect.JOINT_INDEX[name] == value


def test_snake_names_spell_the_pascal_names():
    for pascal, snake in zip(kinect.JOINTS, kinect.SNAKE_NAMES):
        assert snake.replace('_', '') == pascal.lower()
    assert kinect.SNAKE_NAMES[kinect.JOINT_INDEX['WristRight']] == 'wrist_right'


def test_parents_form_one_tree_rooted_at_spine_base():
    parent = kinect.PARENT
    assert parent[kinect.JOINT_INDEX['SpineBase']] == -1
    assert (parent >= 0).sum() == 24
    for j in range(25):
        seen, k = set(), j
        while parent[k] >= 0:
            assert k not in seen, 'cycle in PARENT'
            seen.add(k)
            k = parent[k]
        assert k == kinect.JOINT_INDEX['SpineBase']
    name = dict(enumerate(kinect.JOINTS))
    assert name[parent[kinect.JOINT_INDEX['ThumbRight']]] == 'WristRight'
    assert name[parent[kinect.JOINT_INDEX['HandTipLeft']]] == 'HandLeft'
    assert name[parent[kinect.JOINT_INDEX['ShoulderLeft']]] == 'SpineShoulder'


def test_end_joints_carry_no_orientation_and_bones_point_to_children():
    without = {kinect.JOINTS[j] for j in range(25) if not kinect.HAS_ORIENTATION[j]}
    assert without == {'Head', 'FootLeft', 'FootRight', 'HandTipLeft', 'ThumbLeft',
                       'HandTipRight', 'ThumbRight'}
    for j in range(25):
        child = kinect.BONE_CHILD[j]
        if child >= 0:
            assert kinect.PARENT[child] == j


def test_tracking_states_have_the_sdk_numbers():
    assert [int(s) for s in (TrackingState.NOT_TRACKED, TrackingState.INFERRED,
                             TrackingState.TRACKED)] == [0, 1, 2]


def test_camera_to_ros_maps_each_camera_axis():
    # Camera: x to the sensor's left, y up, z out of the sensor.
    points = np.array([[0.0, 0.0, 2.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    ros = camera_to_ros_positions(points)
    np.testing.assert_allclose(ros, [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    assert np.linalg.det(kinect.CAMERA_TO_ROS) == pytest.approx(1.0)


def test_camera_to_ros_rotation_keeps_the_joint_axes_and_changes_the_reference():
    rng = np.random.default_rng(3)
    quats = Rotation.random(10, random_state=rng).as_quat()
    ros = camera_to_ros_rotations(quats)
    bone_cam = Rotation.from_quat(quats).apply([0.0, 1.0, 0.0])
    bone_ros = Rotation.from_quat(ros).apply([0.0, 1.0, 0.0])
    np.testing.assert_allclose(bone_ros, camera_to_ros_positions(bone_cam), atol=1e-12)
    # An upright bone (y along camera up) is along ROS z.
    upright = camera_to_ros_rotations(np.array([0.0, 0.0, 0.0, 1.0]))
    np.testing.assert_allclose(Rotation.from_quat(upright).apply([0, 1, 0]), [0, 0, 1],
                               atol=1e-12)


def test_camera_to_ros_passes_nan_rows_through():
    quats = np.array([[np.nan] * 4, [0.0, 0.0, 0.0, 1.0]])
    out = camera_to_ros_rotations(quats)
    assert np.isnan(out[0]).all() and np.isfinite(out[1]).all()
    assert np.isnan(camera_to_ros_positions([np.nan, 0.0, 1.0])[1])
    with pytest.raises(ValueError, match=r'\(\.\.\., 3\)'):
        camera_to_ros_positions(np.zeros((2, 4)))


def _frame(time, body_id=1, seed=0):
    rng = np.random.default_rng(seed)
    orientations = Rotation.random(25, random_state=rng).as_quat()
    orientations[~kinect.HAS_ORIENTATION] = np.nan
    return SensorFrame(time, rng.normal(size=(25, 3)), orientations,
                       np.full(25, TrackingState.TRACKED), body_id)


def test_skeleton_from_frames_and_back():
    frames = [_frame(0.1 * i, body_id=7, seed=i) for i in range(4)]
    skeleton = SensorSkeleton.from_frames(frames)
    assert len(skeleton) == 4 and skeleton.body_id == 7
    assert skeleton.rate == pytest.approx(10.0)
    again = skeleton.frame(2)
    np.testing.assert_array_equal(again.positions, frames[2].positions)
    np.testing.assert_array_equal(again.orientations, frames[2].orientations)
    assert again.tracking.dtype == np.int8 and again.time == pytest.approx(0.2)
    assert [f.time for f in skeleton] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert len(skeleton.subset(slice(1, 3))) == 2


def test_skeleton_refuses_frames_of_two_bodies_and_bad_shapes():
    with pytest.raises(ValueError, match='several bodies'):
        SensorSkeleton.from_frames([_frame(0.0, 1), _frame(0.1, 2)])
    with pytest.raises(ValueError, match=r'positions must have shape \(3, 25, 3\)'):
        SensorSkeleton(np.zeros(3), np.zeros((3, 24, 3)), np.zeros((3, 25, 4)),
                       np.zeros((3, 25)))
    with pytest.raises(ValueError, match=r'tracking must have shape \(25,\)'):
        SensorFrame(0.0, np.zeros((25, 3)), np.zeros((25, 4)), np.zeros(24))
    assert len(SensorSkeleton.from_frames([])) == 0
