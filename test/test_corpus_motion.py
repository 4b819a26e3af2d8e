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

"""Building blocks of the corpus: minimum-jerk keys, performers, arm IK, hand and fingers."""

from finger_synth.corpus.animate import finger_rotations, hand_rotation, two_bone_ik
from finger_synth.corpus.keyframes import Channel, minimum_jerk
from finger_synth.corpus.performer import performer_skeleton, Proportions
from finger_synth.motion.finger_angles import finger_local_rotations
from finger_synth.motion.kinematics import rest_positions
from finger_synth.motion.mapping import resolve_mapping
import numpy as np
import pytest
from scipy.spatial.transform import Rotation


def test_minimum_jerk_profile_starts_and_ends_at_rest():
    u = np.linspace(0.0, 1.0, 2001)
    s = minimum_jerk(u)
    assert s[0] == 0.0 and s[-1] == 1.0 and s[1000] == pytest.approx(0.5)
    velocity = np.gradient(s, u)
    assert abs(velocity[0]) < 1e-5 and abs(velocity[-1]) < 1e-5
    assert velocity.max() == pytest.approx(1.875, rel=1e-3)
    assert np.all(np.diff(s) >= 0)


def test_vector_channel_passes_through_its_keys_and_holds_outside():
    channel = Channel(2)
    channel.key(1.0, [0.0, 0.0])
    channel.key(2.0, [1.0, -2.0])
    channel.key(2.0, [2.0, -4.0])  # Same time: replaces.
    channel.key(4.0, [2.0, -4.0])
    out = channel.evaluate(np.array([0.0, 1.0, 1.5, 2.0, 3.0, 5.0]))
    np.testing.assert_allclose(out, [[0, 0], [0, 0], [1, -2], [2, -4], [2, -4], [2, -4]])
    with pytest.raises(ValueError, match='before the last key'):
        channel.key(3.0, [0.0, 0.0])


def test_rotation_channel_slerps_along_the_profile():
    channel = Channel(4, rotation=True)
    channel.key(0.0, [0.0, 0.0, 0.0, 1.0])
    channel.key(1.0, Rotation.from_rotvec([0.0, 0.0, 1.2]).as_quat())
    out = Rotation.from_quat(channel.evaluate(np.array([0.25, 0.5, 1.0])))
    np.testing.assert_allclose(out.as_rotvec()[:, 2], 1.2 * minimum_jerk(np.array(
        [0.25, 0.5, 1.0])), atol=1e-12)


def test_performers_differ_and_keep_the_rig_layout():
    rng = np.random.default_rng(0)
    a, b = (performer_skeleton(Proportions.sample(rng)) for _ in range(2))
    assert a.names == b.names
    assert not np.allclose(a.offsets, b.offsets)
    for skeleton in (a, b):
        joints, end_sites = rest_positions(skeleton)
        toe = skeleton.index('LeftToeBase')
        # Standing on the floor, about adult height.
        assert end_sites[toe][1] == pytest.approx(0.02 * 1.0, abs=0.01)
        assert 1.5 < end_sites[skeleton.index('Head')][1] < 1.95
        resolve_mapping('vicon', skeleton)


def test_two_bone_ik_reaches_the_target_with_rigid_bones():
    rng = np.random.default_rng(1)
    upper, fore = 0.3, 0.26
    shoulder = np.zeros((200, 3))
    direction = rng.normal(size=(200, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    target = direction * rng.uniform(0.2, 0.5, (200, 1))
    pull = rng.normal(size=(200, 3))
    upper_dir, fore_dir, hinge = two_bone_ik(shoulder, target, pull, upper, fore)
    reached = upper * upper_dir + fore * fore_dir
    np.testing.assert_allclose(reached, target, atol=1e-9)
    np.testing.assert_allclose(np.sum(hinge * upper_dir, axis=1), 0.0, atol=1e-9)
    np.testing.assert_allclose(np.sum(hinge * fore_dir, axis=1), 0.0, atol=1e-9)
    # The elbow goes toward the pull, not away from it.
    side = np.sum((upper * upper_dir) * pull, axis=1) - np.sum(
        (upper * upper_dir) * direction, axis=1) * np.sum(pull * direction, axis=1)
    assert (side > -1e-9).all()


def test_hand_rotation_points_the_fingers_and_turns_the_palm():
    for sign in (1.0, -1.0):
        rotation = Rotation.from_quat(hand_rotation((0.0, 1.0, 0.0), (0.0, 0.0, 1.0), sign))
        # Rest hand: fingers along (sign, 0, 0), palm facing -Y.
        np.testing.assert_allclose(rotation.apply([sign, 0.0, 0.0]), [0, 1, 0], atol=1e-12)
        np.testing.assert_allclose(rotation.apply([0.0, -1.0, 0.0]), [0, 0, 1], atol=1e-12)


def test_fast_finger_rotations_match_the_motion_layer():
    skeleton = performer_skeleton()
    mapping = resolve_mapping('vicon', skeleton)
    angles = np.random.default_rng(2).uniform(-1.0, 1.5, (40, 20))
    for side in ('left', 'right'):
        fast = finger_rotations(skeleton, mapping, side, angles)
        reference = finger_local_rotations(skeleton, mapping, side, angles)
        assert fast.keys() == reference.keys()
        for j in fast:
            np.testing.assert_allclose(np.abs(np.sum(fast[j] * reference[j], axis=1)), 1.0,
                                       atol=1e-12)
