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

"""The bridge's TF layout: SensorFrame -> transforms -> SensorFrame, tracking pairs, lines."""

from finger_synth.sensor.kinect import (camera_to_ros_positions, HAS_ORIENTATION, JOINT_INDEX,
                                        N_JOINTS, SensorFrame, SNAKE_NAMES, TrackingState)
from finger_synth.sensor.tf_layout import (frame_from_transforms, joint_frame_name,
                                           parse_joint_frame, skeleton_lines,
                                           skeleton_transforms, tracking_from_key_values,
                                           tracking_key_values)

import numpy as np
import pytest
from scipy.spatial.transform import Rotation


def random_frame(seed=0, body_id=3):
    rng = np.random.default_rng(seed)
    positions = rng.normal(scale=0.5, size=(N_JOINTS, 3)) + [0.0, 0.0, 2.0]
    orientations = Rotation.random(N_JOINTS, random_state=seed).as_quat()
    orientations[~HAS_ORIENTATION] = np.nan
    tracking = np.full(N_JOINTS, TrackingState.TRACKED, dtype=np.int8)
    tracking[JOINT_INDEX['HandTipLeft']] = TrackingState.NOT_TRACKED
    tracking[JOINT_INDEX['ElbowRight']] = TrackingState.INFERRED
    positions[JOINT_INDEX['HandTipLeft']] = np.nan
    return SensorFrame(1.5, positions, orientations, tracking, body_id)


def test_frames_are_named_after_joint_and_body_and_hang_off_the_sensor_frame():
    frame = random_frame()
    transforms = skeleton_transforms(frame, sensor_frame='cam', prefix='p/')
    children = [child for _, child, _, _ in transforms]
    assert {parent for parent, _, _, _ in transforms} == {'cam'}
    assert 'p/wrist_right_3' in children and 'p/spine_base_3' in children
    assert 'p/hand_tip_left_3' not in children  # not tracked: left out, not zeros
    assert len(children) == N_JOINTS - 1


def test_translations_are_the_ros_conversion_and_rotations_unit_with_positive_w():
    frame = random_frame()
    transforms = {child: (t, q) for _, child, t, q in skeleton_transforms(frame)}
    wrist = JOINT_INDEX['WristRight']
    t, q = transforms['wrist_right_3']
    np.testing.assert_allclose(t, camera_to_ros_positions(frame.positions[wrist]))
    assert np.isclose(np.linalg.norm(q), 1.0) and q[3] >= 0.0
    # An end joint has no orientation of its own: identity.
    np.testing.assert_allclose(transforms['head_3'][1], [0.0, 0.0, 0.0, 1.0])
    # REP 103: a point straight out of the sensor is +x.
    frame.positions[wrist] = [0.0, 0.0, 2.0]
    t, _ = {c: (t, q) for _, c, t, q in skeleton_transforms(frame)}['wrist_right_3']
    np.testing.assert_allclose(t, [2.0, 0.0, 0.0], atol=1e-12)


def test_inverse_restores_positions_orientations_and_tracking():
    frame = random_frame()
    transforms = skeleton_transforms(frame, 'kinect_sensor')
    pairs = tracking_key_values(frame)
    back = frame_from_transforms(transforms, 3, 'kinect_sensor',
                                 tracking=tracking_from_key_values(pairs), time=frame.time)
    present = frame.tracking != TrackingState.NOT_TRACKED
    np.testing.assert_allclose(back.positions[present], frame.positions[present], atol=1e-12)
    assert np.isnan(back.positions[~present]).all()
    np.testing.assert_array_equal(back.tracking, frame.tracking)
    both = present & HAS_ORIENTATION
    dots = np.abs(np.sum(back.orientations[both] * frame.orientations[both], axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-12)
    assert np.isnan(back.orientations[~HAS_ORIENTATION]).all()
    assert back.body_id == 3 and back.time == 1.5


def test_inverse_ignores_other_bodies_parents_and_frames():
    a, b = random_frame(0, body_id=1), random_frame(1, body_id=2)
    mixed = (skeleton_transforms(a) + skeleton_transforms(b)
             + [('world', 'wrist_right_1', np.zeros(3), np.array([0, 0, 0, 1.0])),
                ('kinect_sensor', 'rh_index_tip', np.zeros(3), np.array([0, 0, 0, 1.0]))])
    back = frame_from_transforms(mixed, 2, 'kinect_sensor')
    present = b.tracking != TrackingState.NOT_TRACKED
    np.testing.assert_allclose(back.positions[present], b.positions[present], atol=1e-12)
    # Without tracking pairs, whatever is on TF counts as tracked.
    assert (back.tracking[present] == TrackingState.TRACKED).all()


def test_non_finite_positions_are_left_out_and_reported_not_tracked():
    frame = random_frame()
    frame.positions[JOINT_INDEX['WristLeft']] = [np.nan, 0.0, 1.0]
    children = [c for _, c, _, _ in skeleton_transforms(frame)]
    assert 'wrist_left_3' not in children
    assert dict(tracking_key_values(frame))['wrist_left'] == 'not_tracked'


def test_frame_names_parse_back_and_reject_strangers():
    for j in range(N_JOINTS):
        assert parse_joint_frame(joint_frame_name(j, 12, 'x/'), 'x/') == (j, 12)
    for name in ('wrist_right', 'wrist_right_a', 'elbow_1x', 'knuckle_1', 'y/wrist_right_1'):
        assert parse_joint_frame(name, 'x/') is None


def test_tracking_pairs_name_every_joint_and_refuse_unknown_states():
    pairs = tracking_key_values(random_frame())
    assert [k for k, _ in pairs] == list(SNAKE_NAMES)
    assert dict(pairs)['elbow_right'] == 'inferred'
    with pytest.raises(ValueError, match='wrist_left'):
        tracking_from_key_values([('wrist_left', 'sort of')])
    assert tracking_from_key_values([('body_id', '3')]).max() == TrackingState.NOT_TRACKED


def test_skeleton_lines_draw_only_bones_between_present_joints():
    frame = random_frame()
    bones, joints, states = skeleton_lines(frame)
    assert joints.shape == (N_JOINTS - 1, 3) and states.shape == (N_JOINTS - 1,)
    # 24 bones in the Kinect tree, minus HandLeft -> HandTipLeft.
    assert bones.shape == (23, 2, 3)
    assert np.isfinite(bones).all()


def test_wrong_shapes_are_refused_naming_the_field():
    frame = random_frame()
    frame.orientations = np.zeros((24, 4))
    with pytest.raises(ValueError, match='orientations'):
        skeleton_transforms(frame)
