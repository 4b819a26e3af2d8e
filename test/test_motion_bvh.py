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

"""BVH reader and writer: layouts, conventions, round trip and the errors of malformed files."""

from finger_synth.motion.bvh import BVHError, Motion, Skeleton
from finger_synth.motion.bvh_reader import read_bvh
from finger_synth.motion.bvh_writer import write_bvh
from finger_synth.motion.reference_rig import reference_skeleton
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

# Odd channel orders, a 6-channel joint, a joint with a single rotation channel, End Sites,
# centimetres. Line numbers matter to the error tests: MOTION is line 30, frames 33 and 34.
MIXED = """HIERARCHY
ROOT Hips
{
\tOFFSET 1.0 90.0 2.0
\tCHANNELS 6 Zrotation Xposition Yposition Zposition Yrotation Xrotation
\tJOINT Chest
\t{
\t\tOFFSET 0.0 20.0 0.0
\t\tCHANNELS 3 Xrotation Yrotation Zrotation
\t\tJOINT Slider
\t\t{
\t\t\tOFFSET 0.0 10.0 0.0
\t\t\tCHANNELS 6 Xposition Yposition Zposition Yrotation Zrotation Xrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0.0 5.0 0.0
\t\t\t}
\t\t}
\t}
\tJOINT Hinge
\t{
\t\tOFFSET 10.0 0.0 0.0
\t\tCHANNELS 1 Zrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0.0 -4.0 0.0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.0083333
10.0 1.0 95.0 3.0 20.0 -5.0 1.0 2.0 3.0 0.5 11.0 0.0 30.0 -20.0 10.0 45.0
-10.0 2.0 96.0 4.0 -20.0 5.0 -1.0 -2.0 -3.0 1.5 12.0 1.0 -30.0 20.0 -10.0 -45.0
"""
MOTION_LINE = 30
FIRST_FRAME_LINE = 33


@pytest.fixture
def mixed_path(tmp_path):
    path = tmp_path / 'mixed.bvh'
    path.write_text(MIXED)
    return path


def write_text(tmp_path, text, name='bad.bvh'):
    path = tmp_path / name
    path.write_text(text)
    return path


def replace_line(text, line_no, new_line):
    lines = text.split('\n')
    lines[line_no - 1] = new_line
    return '\n'.join(lines)


def test_reads_structure_channels_and_end_sites(mixed_path):
    motion = read_bvh(mixed_path)
    skel = motion.skeleton
    assert skel.names == ['Hips', 'Chest', 'Slider', 'Hinge']
    assert skel.parents.tolist() == [-1, 0, 1, 0]
    assert skel.channels[0] == ('Zrotation', 'Xposition', 'Yposition', 'Zposition',
                                'Yrotation', 'Xrotation')
    assert skel.channels[3] == ('Zrotation',)
    assert sorted(skel.end_sites) == [2, 3]
    np.testing.assert_allclose(skel.end_sites[3], [0.0, -4.0, 0.0])
    assert skel.children(0) == [1, 3]
    assert skel.index('Slider') == 2
    assert motion.values.shape == (2, 16)
    assert motion.frame_time == pytest.approx(0.0083333)
    assert motion.fps == pytest.approx(120.0, rel=1e-4)


def test_scale_multiplies_offsets_end_sites_and_positions_only(mixed_path):
    raw = read_bvh(mixed_path)
    metres = read_bvh(mixed_path, scale=0.01)
    np.testing.assert_allclose(metres.skeleton.offsets, raw.skeleton.offsets * 0.01)
    np.testing.assert_allclose(metres.skeleton.end_sites[2], raw.skeleton.end_sites[2] * 0.01)
    position_cols = [1, 2, 3, 9, 10, 11]
    rotation_cols = [c for c in range(16) if c not in position_cols]
    np.testing.assert_allclose(metres.values[:, position_cols],
                               raw.values[:, position_cols] * 0.01)
    np.testing.assert_array_equal(metres.values[:, rotation_cols], raw.values[:, rotation_cols])


def test_position_channels_replace_the_offset(mixed_path):
    motion = read_bvh(mixed_path)
    trans = motion.local_translations()
    np.testing.assert_allclose(trans[:, 0], [[1.0, 95.0, 3.0], [2.0, 96.0, 4.0]])
    np.testing.assert_allclose(trans[:, 1], [[0.0, 20.0, 0.0]] * 2)
    np.testing.assert_allclose(trans[:, 2], [[0.5, 11.0, 0.0], [1.5, 12.0, 1.0]])


def test_rotation_channels_are_intrinsic_in_file_order(mixed_path):
    # Root channels Z ... Y X: the rotation is Rz(z) @ Ry(y) @ Rx(x) applied to column vectors.
    motion = read_bvh(mixed_path)
    z, y, x = np.radians([10.0, 20.0, -5.0])
    rz = np.array([[np.cos(z), -np.sin(z), 0], [np.sin(z), np.cos(z), 0], [0, 0, 1]])
    ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
    rx = np.array([[1, 0, 0], [0, np.cos(x), -np.sin(x)], [0, np.sin(x), np.cos(x)]])
    got = Rotation.from_quat(motion.local_rotations()[0, 0]).as_matrix()
    np.testing.assert_allclose(got, rz @ ry @ rx, atol=1e-12)
    # The one-channel joint rotates about Z only.
    hinge = Rotation.from_quat(motion.local_rotations()[:, 3]).as_rotvec(degrees=True)
    np.testing.assert_allclose(hinge, [[0, 0, 45.0], [0, 0, -45.0]], atol=1e-9)


def test_known_rotation_pins_the_intrinsic_reading(tmp_path):
    # Zrotation 90 then Xrotation 90 read intrinsically is Rz(90) Rx(90): it takes +Y to +Z.
    # The extrinsic reading (Rx(90) Rz(90)) would take +Y to -X.
    text = """HIERARCHY
ROOT A
{
OFFSET 0 0 0
CHANNELS 3 Zrotation Xrotation Yrotation
End Site
{
OFFSET 0 1 0
}
}
MOTION
Frames: 1
Frame Time: 0.01
90 90 0
"""
    motion = read_bvh(write_text(tmp_path, text, 'pin.bvh'))
    moved = Rotation.from_quat(motion.local_rotations()[0, 0]).apply([0.0, 1.0, 0.0])
    np.testing.assert_allclose(moved, [0.0, 0.0, 1.0], atol=1e-12)


def test_round_trip_keeps_the_numbers(mixed_path, tmp_path):
    motion = read_bvh(mixed_path, scale=0.01)
    out = tmp_path / 'again.bvh'
    write_bvh(motion, out, precision=8)
    again = read_bvh(out)
    assert again.skeleton.names == motion.skeleton.names
    assert again.skeleton.channels == motion.skeleton.channels
    assert again.skeleton.parents.tolist() == motion.skeleton.parents.tolist()
    np.testing.assert_allclose(again.skeleton.offsets, motion.skeleton.offsets, atol=1e-8)
    for j, offset in motion.skeleton.end_sites.items():
        np.testing.assert_allclose(again.skeleton.end_sites[j], offset, atol=1e-8)
    np.testing.assert_allclose(again.values, motion.values, atol=1e-8)
    assert again.frame_time == pytest.approx(motion.frame_time, rel=1e-9)


def test_round_trip_of_a_random_take_on_the_reference_rig(tmp_path):
    rng = np.random.default_rng(7)
    skel = reference_skeleton('mixamo', order='YXZ')
    values = rng.uniform(-170.0, 170.0, (20, skel.n_channels))
    values[:, :3] = rng.uniform(-1.0, 1.0, (20, 3))
    motion = Motion(skel, 1.0 / 120.0, values)
    write_bvh(motion, tmp_path / 'take.bvh')
    again = read_bvh(tmp_path / 'take.bvh')
    np.testing.assert_allclose(again.values, values, atol=5e-7)
    np.testing.assert_allclose(again.local_rotations(), motion.local_rotations(), atol=1e-7)


def test_from_local_reproduces_the_rotations():
    rng = np.random.default_rng(3)
    skel = reference_skeleton('vicon', legs=False)
    quats = Rotation.random(10 * skel.n_joints, random_state=rng).as_quat()
    quats = quats.reshape(10, skel.n_joints, 4)
    root = rng.normal(size=(10, 3))
    for order in ('ZXY', 'xyz', 'YZX'):
        motion = Motion.from_local(skel, 0.01, quats, root, order=order)
        assert motion.skeleton.channels[1] == tuple(f'{a}rotation' for a in order.upper())
        got = Rotation.from_quat(motion.local_rotations().reshape(-1, 4))
        want = Rotation.from_quat(quats.reshape(-1, 4))
        assert np.max((got.inv() * want).magnitude()) < 1e-9
        np.testing.assert_allclose(motion.root_positions(), root)


def test_from_local_names_the_bad_shape():
    skel = reference_skeleton('vicon', legs=False)
    with pytest.raises(ValueError, match=rf'\(F, {skel.n_joints}, 4\)'):
        Motion.from_local(skel, 0.01, np.zeros((3, 5, 4)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match='root_positions'):
        Motion.from_local(skel, 0.01, np.zeros((3, skel.n_joints, 4)), np.zeros((2, 3)))


def test_motion_checks_the_values_shape():
    skel = Skeleton(['A'], [-1], [[0, 0, 0]], [('Xrotation',)])
    with pytest.raises(ValueError, match=r'\(F, 1\)'):
        Motion(skel, 0.01, np.zeros((4, 2)))


def test_end_site_spelling_is_case_insensitive(tmp_path):
    motion = read_bvh(write_text(tmp_path, MIXED.replace('End Site', 'END site'), 'case.bvh'))
    assert sorted(motion.skeleton.end_sites) == [2, 3]


def test_crlf_and_blank_lines_are_accepted(tmp_path):
    reference = read_bvh(write_text(tmp_path, MIXED, 'lf.bvh'))
    for ending in ('\r\n', '\r'):
        text = MIXED.replace('\n', ending) + ending * 2
        motion = read_bvh(write_text(tmp_path, text, 'other.bvh'))
        np.testing.assert_array_equal(motion.values, reference.values)
    bad = MIXED.replace('0.5 11.0', '0.5 x').replace('\n', '\r\n')
    with pytest.raises(BVHError) as caught:
        read_bvh(write_text(tmp_path, bad, 'other.bvh'))
    assert caught.value.line == FIRST_FRAME_LINE


@pytest.mark.parametrize('edit, line, message', [
    # truncated MOTION block: the last frame line is missing
    (lambda t: t.rsplit('\n', 2)[0] + '\n', FIRST_FRAME_LINE + 1, 'truncated'),
    (lambda t: t.rsplit('\n', 2)[0], FIRST_FRAME_LINE + 1, 'truncated'),
    # a frame line cut short
    (lambda t: replace_line(t, FIRST_FRAME_LINE + 1, '-10.0 2.0 96.0'), FIRST_FRAME_LINE + 1,
     'expected 16 values, got 3'),
    # one value too many
    (lambda t: replace_line(t, FIRST_FRAME_LINE, MIXED.split('\n')[FIRST_FRAME_LINE - 1]
                            + ' 1.0'), FIRST_FRAME_LINE, 'expected 16 values, got 17'),
    # non-numeric value
    (lambda t: t.replace('0.5 11.0', '0.5 eleven'), FIRST_FRAME_LINE, "'eleven' is not a number"),
    # NaN and inf
    (lambda t: t.replace('0.5 11.0', '0.5 nan'), FIRST_FRAME_LINE, 'not finite'),
    (lambda t: t.replace('1.5 12.0', '1.5 -inf'), FIRST_FRAME_LINE + 1, 'not finite'),
    # zero and negative frame time
    (lambda t: t.replace('Frame Time: 0.0083333', 'Frame Time: 0'), MOTION_LINE + 2,
     'positive'),
    (lambda t: t.replace('Frame Time: 0.0083333', 'Frame Time: -0.01'), MOTION_LINE + 2,
     'positive'),
    # unbalanced braces: one closing brace too many, one missing
    (lambda t: t.replace('\t}\n}\nMOTION', '\t}\n}\n}\nMOTION'), MOTION_LINE, 'unbalanced'),
    (lambda t: replace_line(t, 19, ''), MOTION_LINE, 'unexpected end of HIERARCHY'),
    # header CHANNELS count larger than the names given: the CHANNELS line is named
    (lambda t: t.replace('CHANNELS 1 Zrotation', 'CHANNELS 2 Zrotation'), 23,
     "joint 'Hinge': CHANNELS 2 but 1 channel names"),
    (lambda t: t.replace('CHANNELS 6 Xposition Yposition Zposition Yrotation Zrotation',
                         'CHANNELS 6 Xposition Yposition Zposition Yrotation'), 13,
     "joint 'Slider': CHANNELS 6 but 5 channel names"),
    # a word that is no channel on the CHANNELS line itself is named
    (lambda t: t.replace('CHANNELS 1 Zrotation', 'CHANNELS 1 Zrot'), 23,
     "joint 'Hinge': 'Zrot' is not a channel name"),
    # the joint name missing: the JOINT (or ROOT) line is named, not the brace's
    (lambda t: t.replace('JOINT Hinge', 'JOINT'), 20,
     "expected a joint name after JOINT, got '{'"),
    (lambda t: t.replace('ROOT Hips', 'ROOT'), 2, "expected a joint name after ROOT, got '{'"),
    # NaN in an OFFSET
    (lambda t: t.replace('OFFSET 10.0 0.0 0.0', 'OFFSET 10.0 nan 0.0'), 22, 'not finite'),
    # more frame lines than Frames
    (lambda t: t.replace('Frames: 2', 'Frames: 1'), FIRST_FRAME_LINE + 1, 'more frame lines'),
    # no MOTION at all
    (lambda t: t.split('MOTION')[0], MOTION_LINE, 'no MOTION'),
])
def test_malformed_files_raise_bvherror_naming_file_and_line(tmp_path, edit, line, message):
    path = write_text(tmp_path, edit(MIXED))
    with pytest.raises(BVHError, match=message) as caught:
        read_bvh(path)
    assert caught.value.line == line
    assert caught.value.path == str(path)
    assert str(caught.value).startswith(f'{path}:{line}: ')


def test_missing_file_and_binary_garbage_are_bvherrors(tmp_path):
    with pytest.raises(BVHError, match='cannot read'):
        read_bvh(tmp_path / 'absent.bvh')
    path = tmp_path / 'binary.bvh'
    path.write_bytes(b'HIERARCHY\n\xff\xfe\x00ROOT')
    with pytest.raises(BVHError) as caught:
        read_bvh(path)
    assert caught.value.line == 2


def test_writer_refuses_what_it_cannot_write(tmp_path):
    skel = Skeleton(['has space'], [-1], [[0, 0, 0]], [('Xrotation',)])
    with pytest.raises(ValueError, match='cannot be written'):
        write_bvh(Motion(skel, 0.01, np.zeros((1, 1))), tmp_path / 'x.bvh')
    skel = Skeleton(['A'], [-1], [[0, 0, 0]], [('Xrotation',)])
    with pytest.raises(ValueError, match='NaN'):
        write_bvh(Motion(skel, 0.01, np.full((1, 1), np.nan)), tmp_path / 'x.bvh')
