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

"""Skeleton mapping: presets, name variants, detection, YAML files and the errors."""

from finger_synth.motion.bvh import Skeleton
from finger_synth.motion.mapping import (BODY_ROLES, detect_preset, MappingError, PRESETS,
                                         REQUIRED_ROLES, resolve_mapping, ROLES)
from finger_synth.motion.reference_rig import reference_skeleton
import numpy as np
import pytest


def renamed(skeleton, rename):
    """Return a copy of ``skeleton`` with each name passed through ``rename``."""
    copy = skeleton.copy()
    copy.names = [rename(n) for n in copy.names]
    return copy


def without(skeleton, drop):
    """Return ``skeleton`` without the joints (and their subtrees) whose name ``drop`` accepts."""
    keep = []
    for j, name in enumerate(skeleton.names):
        parent = skeleton.parents[j]
        if not drop(name) and (parent < 0 or parent in keep):
            keep.append(j)
    parents = [keep.index(skeleton.parents[j]) if skeleton.parents[j] >= 0 else -1
               for j in keep]
    return Skeleton([skeleton.names[j] for j in keep], parents, skeleton.offsets[keep],
                    [skeleton.channels[j] for j in keep],
                    {keep.index(j): o for j, o in skeleton.end_sites.items() if j in keep})


def test_role_lists():
    assert len(REQUIRED_ROLES) == len(BODY_ROLES) + 30
    assert len(set(ROLES)) == len(ROLES)
    assert {'thumb1_l', 'little3_r', 'wrist_l', 'root'} <= set(REQUIRED_ROLES)
    assert set(PRESETS) == {'vicon', 'mixamo'}


def test_vicon_reference_rig_is_detected_and_fully_mapped():
    skel = reference_skeleton('vicon')
    assert detect_preset(skel) == 'vicon'
    mapping = resolve_mapping(None, skel)
    assert mapping.preset == 'vicon'
    assert mapping.name_of('wrist_r') == 'RightHand'
    assert mapping.name_of('shoulder_l') == 'LeftArm'
    assert mapping.name_of('clavicle_l') == 'LeftShoulder'
    assert mapping.name_of('little2_l') == 'LeftHandPinky2'
    assert mapping.name_of('chest') == 'Spine2'
    assert mapping.index_of('thumb1_r') == skel.index('RightHandThumb1')
    assert mapping.finger_indices('left', 'index') == tuple(
        skel.index(f'LeftHandIndex{k}') for k in (1, 2, 3))
    # No tip joints in this naming: the tip is the End Site of joint 3.
    j, offset = mapping.tip('left', 'middle')
    assert j == skel.index('LeftHandMiddle3')
    np.testing.assert_allclose(offset, skel.end_sites[j])


def test_mixamo_rig_is_detected_and_its_tip_joints_are_tips():
    skel = reference_skeleton('mixamo')
    assert detect_preset(skel) == 'mixamo'
    mapping = resolve_mapping(None, skel)
    assert mapping.preset == 'mixamo'
    assert mapping.name_of('thumb1_l') == 'mixamorig:LeftHandThumb1'
    assert mapping.name_of('thumb_tip_l') == 'mixamorig:LeftHandThumb4'
    j, offset = mapping.tip('left', 'thumb')
    assert j == skel.index('mixamorig:LeftHandThumb3')
    np.testing.assert_allclose(offset, skel.offsets[skel.index('mixamorig:LeftHandThumb4')])


def test_namespace_prefix_and_case_are_tolerated():
    skel = renamed(reference_skeleton('vicon'), lambda n: 'Char01:' + n.lower())
    mapping = resolve_mapping('vicon', skel)
    assert mapping.name_of('index3_r') == 'Char01:righthandindex3'
    assert resolve_mapping(None, skel).preset == 'vicon'


def test_spine1_spine2_and_little_variants():
    skel = reference_skeleton('vicon')
    skel = renamed(skel, lambda n: {'Spine': 'Spine1', 'Spine1': 'Spine2',
                                    'Spine2': 'Spine3'}.get(n, n.replace('Pinky', 'Little')))
    mapping = resolve_mapping(None, skel)
    assert mapping.name_of('spine') == 'Spine1'
    assert mapping.name_of('chest') == 'Spine3'
    assert mapping.name_of('little1_l') == 'LeftHandLittle1'


def test_incomplete_mapping_lists_every_missing_role():
    skel = without(reference_skeleton('vicon'), lambda n: n.startswith('RightHandRing'))
    with pytest.raises(MappingError) as caught:
        resolve_mapping('vicon', skel)
    message = str(caught.value)
    for role in ('ring1_r', 'ring2_r', 'ring3_r'):
        assert role in message
    assert 'ring1_l' not in message
    # Fewer required roles: the body alone maps.
    assert resolve_mapping('vicon', skel, required=BODY_ROLES).has('wrist_r')


def test_unknown_naming_is_a_clear_error():
    skel = renamed(reference_skeleton('vicon'), lambda n: 'bone_' + n[::-1])
    with pytest.raises(MappingError, match='cannot detect.*missing roles: root, spine'):
        resolve_mapping(None, skel)
    with pytest.raises(MappingError, match='neither a preset'):
        resolve_mapping('biovision', skel)


def test_duplicate_names_under_two_namespaces_are_ambiguous():
    skel = reference_skeleton('vicon', legs=False)
    both = Skeleton(['A:' + n for n in skel.names] + ['B:Hips'],
                    list(skel.parents) + [0], np.vstack([skel.offsets, [0, 0, 0]]),
                    skel.channels + [skel.channels[1]], skel.end_sites)
    with pytest.raises(MappingError, match='ambiguous.*root'):
        resolve_mapping('vicon', both)


def test_flat_yaml_table(tmp_path):
    base = reference_skeleton('vicon', legs=False)
    skel = renamed(base, lambda n: 'x_' + n)
    lines = [f'{role}: x_{resolve_mapping("vicon", base).name_of(role)}'
             for role in REQUIRED_ROLES]
    path = tmp_path / 'rig.yaml'
    path.write_text('\n'.join(lines) + '\n')
    mapping = resolve_mapping(path, skel)
    assert mapping.preset is None
    assert mapping.name_of('wrist_l') == 'x_LeftHand'
    assert mapping.up_axis == 'y'


def test_yaml_on_top_of_a_preset_with_axes(tmp_path):
    skel = renamed(reference_skeleton('vicon'), lambda n: {'LeftHand': 'L_Wrist'}.get(n, n))
    path = tmp_path / 'rig.yaml'
    path.write_text('preset: vicon\nup_axis: z\nforward_axis: -y\njoints:\n  wrist_l: L_Wrist\n')
    mapping = resolve_mapping(str(path), skel)
    assert mapping.name_of('wrist_l') == 'L_Wrist'
    assert mapping.name_of('wrist_r') == 'RightHand'
    np.testing.assert_array_equal(mapping.up_vector(), [0, 0, 1])
    np.testing.assert_array_equal(mapping.forward_vector(), [0, -1, 0])
    again = resolve_mapping(mapping.to_dict(), skel)
    assert again.joints == mapping.joints


@pytest.mark.parametrize('text, message', [
    ('preset: vicon\njoints:\n\twrist_l: LeftHand\n', r'rig.yaml:3: not valid YAML'),
    ('preset: vicon\njoints:\n  wrist_left: LeftHand\n', 'unknown roles wrist_left'),
    ('preset: vicon\njoints:\n  wrist_l: NoSuchJoint\n', "wrist_l -> 'NoSuchJoint'"),
    ('preset: vicon\nup_axis: w\n', 'up_axis must be one of'),
    ('preset: motionbuilder\n', "unknown preset 'motionbuilder'"),
    ('- a\n- b\n', 'expected a mapping'),
    ('root: Hips\n', 'missing roles: spine, neck'),
    ('preset: vicon\njoints:\n  wrist_r: LeftHand\n', 'more than one role: LeftHand'),
])
def test_bad_yaml_is_a_mapping_error_naming_the_file(tmp_path, text, message):
    path = tmp_path / 'rig.yaml'
    path.write_text(text)
    with pytest.raises(MappingError, match=message) as caught:
        resolve_mapping(path, reference_skeleton('vicon'))
    assert str(path) in str(caught.value)
