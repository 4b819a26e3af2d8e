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
The hand URDF: joint names, limits, tree, forward kinematics, and its attachment to the wrists.

Forward kinematics is computed here from the URDF's own origins and axes (URDF rpy = fixed-axis
roll, pitch, yaw), then checked against poses whose answer is known by hand, and against the
Kinect wrist frames the bridge publishes for a projected mocap take.
"""

from pathlib import Path
import xml.etree.ElementTree as ElementTree

from finger_synth.corpus.generator import generate_take, TakeSpec
from finger_synth.motion.finger_angles import finger_angles, FINGER_JOINTS, joint_names
from finger_synth.motion.mapping import resolve_mapping
from finger_synth.motion.resample import resample
from finger_synth.sensor.kinect import JOINT_INDEX
from finger_synth.sensor.simulator import SensorNoise, simulate_take
from finger_synth.synthesis.joint_limits import read_joint_limits
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
import yaml

URDF = Path(__file__).resolve().parents[1] / 'urdf' / 'hands.urdf'
SIDES = {'left': 'lh_', 'right': 'rh_'}


class Joint:
    def __init__(self, element):
        self.name = element.get('name')
        self.type = element.get('type')
        self.parent = element.find('parent').get('link')
        self.child = element.find('child').get('link')
        origin = element.find('origin')
        xyz = origin.get('xyz', '0 0 0') if origin is not None else '0 0 0'
        rpy = origin.get('rpy', '0 0 0') if origin is not None else '0 0 0'
        self.xyz = np.array([float(v) for v in xyz.split()])
        self.rpy = np.array([float(v) for v in rpy.split()])
        axis = element.find('axis')
        self.axis = np.array([float(v) for v in axis.get('xyz').split()]) \
            if axis is not None else None
        limit = element.find('limit')
        self.limit = limit


@pytest.fixture(scope='module')
def robot():
    root = ElementTree.parse(URDF).getroot()
    joints = {j.get('name'): Joint(j) for j in root.findall('joint')}
    links = {link.get('name') for link in root.findall('link')}
    return root, joints, links


def fk(joints, angles, link, base):
    """Pose (rotation, position) of ``link`` in frame ``base`` for joint angles (dict)."""
    by_child = {j.child: j for j in joints.values()}
    chain = []
    while link != base:
        joint = by_child[link]
        chain.append(joint)
        link = joint.parent
    rotation, position = Rotation.identity(), np.zeros(3)
    for joint in reversed(chain):
        position = position + rotation.apply(joint.xyz)
        rotation = rotation * Rotation.from_euler('xyz', joint.rpy)
        if joint.type == 'revolute':
            rotation = rotation * Rotation.from_rotvec(joint.axis * angles.get(joint.name, 0.0))
    return rotation, position


def tip(joints, prefix, finger, angles=None, base=None):
    return fk(joints, angles or {}, f'{prefix}{finger}_tip', base or f'{prefix}palm')[1]


def test_each_hand_has_the_twenty_finger_joints_and_nothing_else_moves(robot):
    _, joints, _ = robot
    revolute = {j.name for j in joints.values() if j.type == 'revolute'}
    assert revolute == set(joint_names('left')) | set(joint_names('right'))
    assert len(revolute) == 2 * len(FINGER_JOINTS) == 40
    assert {j.type for j in joints.values()} == {'revolute', 'fixed', 'floating'}


def test_tree_has_one_root_and_floating_mounts_robot_state_publisher_skips(robot):
    _, joints, links = robot
    children = [j.child for j in joints.values()]
    assert len(children) == len(set(children))  # one parent per link
    assert links - set(children) == {'hands_root'}
    floating = {j.child: j.parent for j in joints.values() if j.type == 'floating'}
    assert floating == {'lh_mount': 'hands_root', 'rh_mount': 'hands_root'}
    for joint in joints.values():
        assert joint.parent in links and joint.child in links


def test_limits_are_human_and_in_radians(robot):
    _, joints, _ = robot
    for joint in joints.values():
        if joint.type != 'revolute':
            continue
        lower, upper = float(joint.limit.get('lower')), float(joint.limit.get('upper'))
        assert -1.0 <= lower < 0.0 < upper <= 2.4, joint.name  # radians, not degrees
        assert float(joint.limit.get('effort')) > 0 and float(joint.limit.get('velocity')) > 0
        assert np.isclose(np.linalg.norm(joint.axis), 1.0)
        if joint.name.endswith(('_pip', '_mcp_flex', '_dip')):
            assert upper >= 1.5, joint.name  # fingers curl to a fist
        if joint.name.endswith('_mcp_abd'):
            assert upper <= 0.7 and lower <= -0.75, joint.name  # BEAT2: -45 degrees
        if joint.name.endswith('_mcp_flex'):
            assert upper >= 2.25 and lower <= -0.7, joint.name  # ZEGGS: 127 and -39 degrees
    limits = read_joint_limits(URDF)  # the synthesis node's own reader agrees
    assert len(limits) == 40


def test_rest_pose_fingers_point_distally_along_the_palm(robot):
    _, joints, _ = robot
    for prefix in SIDES.values():
        for finger, length in (('index', 0.090 + 0.045 + 0.025 + 0.020),
                               ('middle', 0.093 + 0.050 + 0.030 + 0.022)):
            position = tip(joints, prefix, finger)
            assert position[1] == pytest.approx(length)
            assert position[2] == pytest.approx(0.0)


@pytest.mark.parametrize('prefix', SIDES.values())
def test_flexion_curls_toward_the_palm_and_a_fist_folds_back(robot, prefix):
    _, joints, _ = robot
    mcp = fk(joints, {}, f'{prefix}index_proximal', f'{prefix}palm')[1]
    bent = tip(joints, prefix, 'index', {f'{prefix}index_mcp_flex': np.pi / 2})
    np.testing.assert_allclose(bent, mcp + [0.0, 0.0, 0.045 + 0.025 + 0.020], atol=1e-9)
    fist = {f'{prefix}index_{j}': np.pi / 2 for j in ('mcp_flex', 'pip', 'dip')}
    np.testing.assert_allclose(tip(joints, prefix, 'index', fist),
                               mcp + [0.0, -0.025, 0.045 - 0.020], atol=1e-9)


@pytest.mark.parametrize('side, prefix', SIDES.items())
def test_abduction_moves_away_from_the_middle_finger(robot, side, prefix):
    _, joints, _ = robot
    middle = tip(joints, prefix, 'middle')
    for finger in ('index', 'ring', 'little'):
        rest = tip(joints, prefix, finger)
        spread = tip(joints, prefix, finger, {f'{prefix}{finger}_mcp_abd': 0.3})
        assert abs(spread[0] - middle[0]) > abs(rest[0] - middle[0]) + 0.01, finger
    # Thumb: CMC abduction toward the palm (+z), flexion across it toward the little finger.
    rest = tip(joints, prefix, 'thumb')
    little = tip(joints, prefix, 'little')
    assert tip(joints, prefix, 'thumb', {f'{prefix}thumb_cmc_abd': 0.8})[2] > rest[2] + 0.03
    flexed = tip(joints, prefix, 'thumb', {f'{prefix}thumb_cmc_flex': 0.8})
    assert abs(flexed[0] - little[0]) < abs(rest[0] - little[0]) - 0.02


@pytest.mark.parametrize('prefix', SIDES.values())
def test_abduction_spreads_a_flexed_finger_as_much_as_a_straight_one(robot, prefix):
    """Flexion first, then abduction (finger_angles' order): no lock at 90 degrees of flexion."""
    _, joints, _ = robot
    length = 0.045 + 0.025 + 0.020
    for flexion in (0.0, np.pi / 2, 1.6):
        bent = {f'{prefix}index_mcp_flex': flexion}
        spread = dict(bent, **{f'{prefix}index_mcp_abd': 0.3})
        shift = tip(joints, prefix, 'index', spread) - tip(joints, prefix, 'index', bent)
        assert abs(shift[0]) == pytest.approx(length * np.sin(0.3), rel=1e-9), flexion


def test_hands_are_mirror_images(robot):
    _, joints, _ = robot
    angles = {'thumb_cmc_abd': 0.4, 'thumb_cmc_flex': 0.3, 'thumb_mcp': 0.5, 'index_mcp_abd': 0.2,
              'index_pip': 0.7, 'little_mcp_abd': 0.3, 'ring_dip': 0.4}
    for finger in ('thumb', 'index', 'ring', 'little'):
        left = tip(joints, 'lh_', finger, {'lh_' + k: v for k, v in angles.items()})
        right = tip(joints, 'rh_', finger, {'rh_' + k: v for k, v in angles.items()})
        np.testing.assert_allclose(left, right * [-1.0, 1.0, 1.0], atol=1e-12)


@pytest.fixture(scope='module')
def projected_take():
    motion, _, _ = generate_take(TakeSpec('t', 'freeform', 0, n_gestures=2), seed=5, fps=60)
    mapping = resolve_mapping('vicon', motion.skeleton)
    sensor = simulate_take(motion, mapping, SensorNoise.none(), seed=0, rate=30.0)
    return motion, mapping, sensor


def test_hands_attached_to_the_bridge_wrist_frames_point_where_the_sensor_sees_them(
        robot, projected_take):
    """The URDF under the Kinect wrist frame: fingers toward HandTip, thumb toward Thumb."""
    _, joints, _ = robot
    _, _, sensor = projected_take
    for side, prefix in SIDES.items():
        name = side.capitalize()
        wrist = JOINT_INDEX['Wrist' + name]
        frames = Rotation.from_quat(sensor.orientations[:, wrist])
        seen_tip = sensor.positions[:, JOINT_INDEX['HandTip' + name]] - sensor.positions[:, wrist]
        seen_thumb = sensor.positions[:, JOINT_INDEX['Thumb' + name]] - \
            sensor.positions[:, wrist]
        for finger, seen, max_degrees in (('middle', seen_tip, 15.0),
                                          ('thumb', seen_thumb, 40.0)):
            model = frames.apply(tip(joints, prefix, finger, base=f'{prefix}mount'))
            cosine = np.sum(model * seen, axis=1) / (
                np.linalg.norm(model, axis=1) * np.linalg.norm(seen, axis=1))
            assert np.degrees(np.arccos(np.median(cosine))) < max_degrees, (side, finger)


def test_limits_hold_the_finger_angles_the_model_learns(robot, projected_take):
    _, joints, _ = robot
    motion, mapping, _ = projected_take
    motion = resample(motion, 30.0)
    for side, prefix in SIDES.items():
        angles = finger_angles(motion, mapping, side)
        for k, name in enumerate(joint_names(side)):
            limit = joints[name].limit
            lower, upper = float(limit.get('lower')), float(limit.get('upper'))
            assert lower - 1e-6 <= angles[:, k].min() and angles[:, k].max() <= upper + 1e-6, \
                f'{name}: corpus range [{angles[:, k].min():.2f}, {angles[:, k].max():.2f}] ' \
                f'outside [{lower}, {upper}]'


def test_urdf_survives_a_yaml_parsed_launch_parameter():
    """ROS 2 XML launch files YAML-parse param values; the URDF must come through whole."""
    text = URDF.read_text()
    value = yaml.safe_load(text)
    assert isinstance(value, str)
    parsed = ElementTree.fromstring(value.split('?>', 1)[1])
    assert len(parsed.findall('joint')) == len(ElementTree.parse(URDF).getroot().findall('joint'))
