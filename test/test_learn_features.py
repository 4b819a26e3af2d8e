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

"""Hand features: batch against streaming, invariances, missing joints, the spec."""

import dataclasses
import json

from finger_synth.evaluation.synthetic import waving_frames
from finger_synth.learn import features
from finger_synth.learn.feature_history import FeatureHistory, step_histories
from finger_synth.learn.feature_streams import (BodyFeatureStream, HandFeatureStream,
                                                update_body_streams)
from finger_synth.learn.features import hand_features, HandFeatureSpec
from finger_synth.learn.wrist_signal import wrist_signal
from finger_synth.sensor import kinect
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

J = kinect.JOINT_INDEX


def make_body(n_frames, seed=0, size=1.0, fps=30.0):
    """
    Build a hand-made sensor skeleton: torso turning, both arms swinging (mirror-symmetric).

    World: x forward, y left, z up; the body stands at (1, 2, 0) and yaws slowly.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) / fps
    phase = rng.uniform(0, 2 * np.pi)
    positions = np.full((n_frames, 25, 3), np.nan)
    yaw = Rotation.from_euler('z', 0.3 * np.sin(0.5 * t)[:, None])
    base = np.array([1.0, 2.0, 1.0])
    local = {}
    local['SpineBase'] = np.zeros((n_frames, 3))
    local['SpineShoulder'] = np.tile([0.0, 0.0, 0.5], (n_frames, 1))
    local['HipLeft'] = np.tile([0.0, 0.1, -0.05], (n_frames, 1))
    local['HipRight'] = np.tile([0.0, -0.1, -0.05], (n_frames, 1))
    swing = 0.8 * (1 - np.cos(2 * np.pi * 0.4 * t + phase))
    bend = 0.3 + 0.6 * (1 - np.cos(2 * np.pi * 0.7 * t))
    for side, sign in (('Left', 1.0), ('Right', -1.0)):
        shoulder = np.tile([0.0, sign * 0.2, 0.5], (n_frames, 1))
        upper = np.stack([np.sin(swing), sign * 0.1 * np.ones(n_frames), -np.cos(swing)], 1)
        fore_angle = swing + bend
        fore = np.stack([np.sin(fore_angle), sign * 0.05 * np.ones(n_frames),
                         -np.cos(fore_angle)], 1)
        elbow = shoulder + 0.3 * upper / np.linalg.norm(upper, axis=1, keepdims=True)
        wrist = elbow + 0.27 * fore / np.linalg.norm(fore, axis=1, keepdims=True)
        hand = wrist + 0.08 * fore / np.linalg.norm(fore, axis=1, keepdims=True)
        thumb = wrist + np.array([0.03, sign * 0.03, 0.0])
        for name, value in (('Shoulder', shoulder), ('Elbow', elbow), ('Wrist', wrist),
                            ('Hand', hand), ('Thumb', thumb)):
            local[name + side] = value
    for name, value in local.items():
        positions[:, J[name]] = base + size * yaw.apply(value)
    tracking = np.where(np.isfinite(positions[..., 0]), kinect.TrackingState.TRACKED,
                        kinect.TrackingState.NOT_TRACKED).astype(np.int8)
    orientations = np.full((n_frames, 25, 4), np.nan)
    return kinect.SensorSkeleton(t, positions, orientations, tracking)


def _damage(skeleton, seed):
    """Untrack a joint here and there, make one NaN, drop frames, mark some INFERRED."""
    rng = np.random.default_rng(seed)
    keep = np.sort(rng.choice(len(skeleton), size=len(skeleton) - 10, replace=False))
    positions = skeleton.positions[keep].copy()
    tracking = skeleton.tracking[keep].copy()
    times = skeleton.times[keep].copy()
    times[60:] += 0.5  # a gap longer than max_gap
    for i in rng.choice(len(times), size=8, replace=False):
        tracking[i, J['WristRight']] = kinect.TrackingState.NOT_TRACKED
    for i in rng.choice(len(times), size=8, replace=False):
        tracking[i, J['ElbowRight']] = kinect.TrackingState.INFERRED
    positions[5, J['ShoulderLeft'], 1] = np.nan
    return kinect.SensorSkeleton(times, positions, skeleton.orientations[keep], tracking)


@pytest.mark.parametrize('side', ['left', 'right'])
def test_stream_gives_the_batch_numbers_exactly(side):
    skeleton = _damage(make_body(150, seed=1), seed=2)
    spec = HandFeatureSpec(groups=features.PAPER_GROUPS + ('thumb', 'distance',
                                                           'wrist_position'),
                           weights={'delta_v': 0.1})
    batch = hand_features(skeleton, side, spec)
    stream = HandFeatureStream(side, spec)
    online = np.array([stream.update(skeleton.frame(i)) for i in range(len(skeleton))])
    np.testing.assert_array_equal(online, batch)
    assert np.isnan(batch).any(axis=1).sum() >= 1
    stream.reset()
    again = np.array([stream.update(skeleton.frame(i)) for i in range(len(skeleton))])
    np.testing.assert_array_equal(again, batch)


@pytest.mark.parametrize('side', ['left', 'right'])
def test_features_of_many_skeletons_are_each_ones_streamed_rows_exactly(side):
    # Damaged skeletons (gaps, untracked and NaN joints) of different lengths, one that never
    # has the hand, stepped side by side: each one's rows are its own stream's, to the bit.
    spec = HandFeatureSpec(groups=features.PAPER_GROUPS + ('thumb', 'wrist_angles'),
                           weights={'delta_v': 0.1})
    skeletons = [_damage(make_body(n, seed=20 + n), seed=n) for n in (150, 90, 150, 70)]
    blind = make_body(40, seed=3)
    blind.tracking[:, J['WristLeft']] = kinect.TrackingState.NOT_TRACKED
    blind.tracking[:, J['WristRight']] = kinect.TrackingState.NOT_TRACKED
    skeletons.append(blind)
    together = features.hand_features_of(skeletons, side, spec)
    for skeleton, rows in zip(skeletons, together):
        stream = HandFeatureStream(side, spec)
        online = np.array([stream.update(skeleton.frame(i)) for i in range(len(skeleton))])
        np.testing.assert_array_equal(rows, online)
    assert np.isnan(together[-1]).all() and np.isfinite(together[0]).all(axis=1).sum() > 100
    assert features.hand_features_of([], side, spec) == []


@pytest.mark.parametrize('mirror_left', [True, False])
def test_body_stream_rows_are_each_hands_batch_numbers_exactly(mirror_left):
    # Damaged frames make one hand's row NaN while the other's goes on, and gaps restart the
    # histories: every row must still be bit-equal to that hand's batch features.
    skeleton = _damage(make_body(150, seed=4), seed=5)
    spec = HandFeatureSpec(mirror_left=mirror_left, weights={'delta_v': 0.1})
    sides = ('left', 'right')
    stream = BodyFeatureStream(sides, spec)
    online = np.array([stream.update(skeleton.frame(i)) for i in range(len(skeleton))])
    for k, side in enumerate(sides):
        np.testing.assert_array_equal(online[:, k], hand_features(skeleton, side, spec))
    assert (np.isnan(online[:, 0]).any(axis=1) != np.isnan(online[:, 1]).any(axis=1)).any()
    stream.reset()
    np.testing.assert_array_equal(stream.update(skeleton.frame(0)), online[0])


@pytest.mark.parametrize('mirror_left', [True, False])
def test_bodies_stepped_together_give_each_bodys_own_rows_exactly(mirror_left):
    # Three bodies, damaged differently (NaN rows, gaps), stepped in one geometry step: each
    # body's rows must be bit-equal to its hands' batch features.
    skeletons = [_damage(make_body(120, seed=4 + b), seed=10 + b) for b in range(3)]
    n = min(len(s) for s in skeletons)  # damage drops frames
    skeletons = [s.subset(np.arange(n)) for s in skeletons]
    spec = HandFeatureSpec(mirror_left=mirror_left, weights={'delta_v': 0.1})
    sides = ('left', 'right')
    streams = [BodyFeatureStream(sides, spec) for _ in skeletons]
    online = [update_body_streams(streams, [s.frame(i) for s in skeletons]) for i in range(n)]
    for b, skeleton in enumerate(skeletons):
        rows = np.array([frame_rows[b] for frame_rows in online])
        for k, side in enumerate(sides):
            np.testing.assert_array_equal(rows[:, k], hand_features(skeleton, side, spec))
    # Streams of different specs are stepped one by one, with the same result.
    other = BodyFeatureStream(sides, HandFeatureSpec(mirror_left=not mirror_left))
    mixed = update_body_streams([BodyFeatureStream(sides, spec), other],
                                [skeletons[0].frame(0)] * 2)
    np.testing.assert_array_equal(mixed[0], online[0][0])
    with pytest.raises(ValueError, match='positions'):
        update_body_streams(streams[:2], [skeletons[0].frame(0), kinect.SensorFrame(
            time=0.0, positions=np.zeros((3, 3)), orientations=np.zeros((3, 4)),
            tracking=np.zeros(3, np.int8), body_id=1)])


@pytest.mark.parametrize('smoothing', [0.0, 0.6])
def test_histories_stepped_together_move_as_each_ones_own_step(smoothing):
    # Every group (velocities and wrist angles too), rows that restart (first frames, a gap,
    # time standing still) among rows in their steady branch: the rows and the histories'
    # states must be bit-equal to stepping each history alone.
    spec = HandFeatureSpec(groups=tuple(features.GROUP_SIZES), smoothing=smoothing)
    rng = np.random.default_rng(21)
    n = 5
    alone = [FeatureHistory() for _ in range(n)]
    together = [FeatureHistory() for _ in range(n)]
    times = np.zeros(n)
    for frame in range(40):
        times = times + 1 / 30
        if frame == 12:
            times[1] += 1.0  # past max_gap: that row restarts
        if frame == 20:
            times[3] -= 1 / 30  # time stands still: that row restarts
        joints = rng.normal(size=(n, 3, 3))
        directions = rng.normal(size=(n, 4, 3))
        directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
        lengths = rng.uniform(0.5, 0.7, n)
        rest = rng.normal(size=(n, 3))
        expected = np.array([h.step(float(times[k]), joints[k], directions[k],
                                    float(lengths[k]), rest[k], spec)
                             for k, h in enumerate(alone)])
        rows = step_histories(together, times, joints, directions, lengths, rest, spec)
        np.testing.assert_array_equal(rows, expected)
        for mine, theirs in zip(together, alone):
            assert (mine.length_sum, mine.length_count, mine.time, mine.distance,
                    mine.speed) == (theirs.length_sum, theirs.length_count, theirs.time,
                                    theirs.distance, theirs.speed)
            np.testing.assert_array_equal(mine.joints, theirs.joints)
    assert np.abs(expected[:, spec.n_features - 3:]).max() > 0  # the wrist angles are there


def test_missing_joint_gives_a_nan_row_and_keeps_the_history():
    skeleton = make_body(40, seed=3)
    tracking = skeleton.tracking.copy()
    tracking[20, J['WristRight']] = kinect.TrackingState.NOT_TRACKED
    damaged = kinect.SensorSkeleton(skeleton.times, skeleton.positions,
                                    skeleton.orientations, tracking)
    spec = HandFeatureSpec(groups=('wrist_velocity',), smoothing=0.0)
    clean = hand_features(skeleton, 'right', spec)
    out = hand_features(damaged, 'right', spec)
    assert np.all(np.isnan(out[20]))
    assert np.all(np.isfinite(np.delete(out, 20, axis=0)))
    # Frame 21 differences against frame 19 over two frame times: the mean of the two
    # one-frame velocities, not a restart.
    np.testing.assert_allclose(out[21], 0.5 * (clean[20] + clean[21]), atol=1e-3)
    assert np.linalg.norm(out[21]) > 0.1
    # The left arm does not need the right wrist.
    assert np.all(np.isfinite(hand_features(damaged, 'left', spec)))


def test_inferred_joints_can_be_refused():
    skeleton = make_body(10, seed=4)
    tracking = skeleton.tracking.copy()
    tracking[3, J['ElbowLeft']] = kinect.TrackingState.INFERRED
    damaged = kinect.SensorSkeleton(skeleton.times, skeleton.positions,
                                    skeleton.orientations, tracking)
    assert np.all(np.isfinite(hand_features(damaged, 'left', HandFeatureSpec())))
    strict = hand_features(damaged, 'left', HandFeatureSpec(accept_inferred=False))
    assert np.isnan(strict[3]).all() and np.isfinite(np.delete(strict, 3, axis=0)).all()


def test_features_ignore_placement_heading_and_body_size():
    skeleton = make_body(90, seed=5)
    moved = make_body(90, seed=5, size=1.25)
    turn = Rotation.from_euler('zyx', [1.2, 0.1, -0.2])
    moved_positions = turn.apply(moved.positions.reshape(-1, 3)).reshape(moved.positions.shape)
    moved = kinect.SensorSkeleton(moved.times, moved_positions + np.array([3.0, -1.0, 0.5]),
                                  moved.orientations, moved.tracking)
    spec = HandFeatureSpec(groups=features.PAPER_GROUPS + ('wrist_position', 'distance'))
    for side in ('left', 'right'):
        np.testing.assert_allclose(hand_features(moved, side, spec),
                                   hand_features(skeleton, side, spec), atol=1e-9)


def test_mirroring_makes_the_symmetric_arms_equal():
    skeleton = make_body(60, seed=6)
    left = hand_features(skeleton, 'left')
    right = hand_features(skeleton, 'right')
    np.testing.assert_allclose(left, right, atol=1e-12)
    unmirrored = hand_features(skeleton, 'left', HandFeatureSpec(mirror_left=False))
    names = HandFeatureSpec().names()
    lateral = [i for i, name in enumerate(names) if name.endswith('.y')]
    np.testing.assert_allclose(unmirrored[:, lateral], -right[:, lateral], atol=1e-12)


def test_known_pose_directions_and_first_frame_velocity():
    skeleton = make_body(5, seed=0)
    positions = skeleton.positions.copy()
    # Right arm straight down from the shoulder, hand continuing the forearm.
    shoulder = positions[:, J['ShoulderRight']]
    positions[:, J['ElbowRight']] = shoulder - [0, 0, 0.3]
    positions[:, J['WristRight']] = shoulder - [0, 0, 0.55]
    positions[:, J['HandRight']] = shoulder - [0, 0, 0.65]
    straight = kinect.SensorSkeleton(skeleton.times, positions, skeleton.orientations,
                                     skeleton.tracking)
    spec = HandFeatureSpec()
    out = hand_features(straight, 'right', spec)
    names = spec.names()
    down = np.array([0.0, 0.0, -1.0])
    for k in range(len(out)):
        for group in ('upper_arm', 'forearm', 'hand'):
            cols = [names.index(f'{group}.{a}') for a in 'xyz']
            # The body yawed, the arm did not: still straight down in the root frame.
            np.testing.assert_allclose(out[k, cols], down, atol=1e-9)
    velocity_cols = [i for i, n in enumerate(names) if 'velocity' in n or 'delta' in n]
    np.testing.assert_array_equal(out[0, velocity_cols], 0.0)


def test_weights_scale_their_columns():
    skeleton = make_body(30, seed=7)
    plain = hand_features(skeleton, 'right', HandFeatureSpec())
    spec = HandFeatureSpec(weights={'forearm': 2.0, 'delta_v': 0.0})
    weighted = hand_features(skeleton, 'right', spec)
    names = spec.names()
    for i, name in enumerate(names):
        factor = 2.0 if name.startswith('forearm') else 0.0 if name == 'delta_v' else 1.0
        np.testing.assert_allclose(weighted[:, i], factor * plain[:, i])


def test_spec_round_trips_through_json_and_refuses_nonsense():
    spec = HandFeatureSpec(groups=('forearm', 'delta_d'), weights={'forearm': 0.5},
                           rest_wrist={'left': [0.1, 0.2, -0.9], 'right': [0, 0, -1]},
                           root_lateral='hips', max_gap=0.5)
    again = HandFeatureSpec.from_dict(json.loads(json.dumps(spec.to_dict())))
    assert again == spec
    assert again.n_features == 4 and again.names() == ['forearm.x', 'forearm.y', 'forearm.z',
                                                       'delta_d']
    for bad in ({'groups': ['elbows']}, {'weights': {'forearm': -1}},
                {'rest_wrist': {'left': [1, 2]}}, {'root_lateral': 'knees'},
                {'max_gap': 0}, {'colour': 'red'}):
        with pytest.raises(ValueError):
            HandFeatureSpec.from_dict(bad)
    with pytest.raises(ValueError, match='side'):
        hand_features(make_body(3), 'middle')


def test_wrist_signal_on_a_known_motion():
    skeleton = make_body(120, seed=8)
    signal = wrist_signal(skeleton, 'right')
    d, v = signal.distance(), signal.speed
    assert d.shape == v.shape == (120,)
    # Reference: wrist relative to shoulder, in arm lengths, numerically differentiated.
    wrist = skeleton.positions[:, J['WristRight']] - skeleton.positions[:, J['ShoulderRight']]
    arm = 0.57
    expected = np.linalg.norm(np.gradient(wrist, skeleton.times, axis=0), axis=1) / arm
    # The torso yaw adds a rotation of the whole arm the root frame removes: compare loosely.
    assert np.corrcoef(v, expected)[0, 1] > 0.95
    assert d.min() < 0.1 * d.max()
    rest = np.array([0.0, 0.0, -1.0])
    d_fixed = signal.distance(rest)
    assert not np.allclose(d_fixed, d)


def test_smoothing_tames_sensor_jitter_in_the_differenced_features():
    clean = make_body(300, seed=9)
    rng = np.random.default_rng(9)
    jitter = 0.005 * rng.standard_normal(clean.positions.shape)
    noisy = kinect.SensorSkeleton(clean.times, clean.positions + jitter, clean.orientations,
                                  clean.tracking)
    names = HandFeatureSpec().names()
    errors = {}
    for smoothing in (0.0, 0.6):
        spec = HandFeatureSpec(smoothing=smoothing)
        diff = hand_features(noisy, 'right', spec) - hand_features(clean, 'right', spec)
        errors[smoothing] = {n: np.sqrt(np.mean(diff[10:, i] ** 2)) for i, n in
                             enumerate(names)}
    # An exponential filter with weight 0.6 passes a quarter of white noise's variance.
    for name in ('delta_d', 'delta_v', 'distance'):
        assert errors[0.6][name] < 0.7 * errors[0.0][name], (name, errors)
    # Directions are not smoothed.
    assert errors[0.6]['forearm.x'] == errors[0.0]['forearm.x']
    with pytest.raises(ValueError, match='smoothing'):
        HandFeatureSpec(smoothing=1.0)


def test_camera_and_ros_sensor_frames_give_the_same_features():
    # The bridge publishes REP 103 frames, training projects to camera space: the root frame
    # built from the body makes the two agree.
    skeleton = make_body(40, seed=10)
    ros = kinect.SensorSkeleton(skeleton.times, kinect.camera_to_ros_positions(
        skeleton.positions), skeleton.orientations, skeleton.tracking)
    for side in ('left', 'right'):
        np.testing.assert_allclose(hand_features(ros, side), hand_features(skeleton, side),
                                   atol=1e-9)


@pytest.mark.parametrize('spec', [HandFeatureSpec(), HandFeatureSpec(
    groups=('upper_arm', 'forearm', 'hand', 'delta_d'), root_lateral='hips')])
def test_required_joints_are_exactly_the_joints_a_feature_row_needs(spec):
    frame = waving_frames(1, seed=3)[0]
    for side in features.SIDES:
        required = set(spec.required_joints(side))
        assert [kinect.JOINTS.index(n) for n in spec.required_joints(side)] == \
            sorted(set(spec.joint_indices(side)))  # SDK order
        for j, name in enumerate(kinect.JOINTS):
            positions = frame.positions.copy()
            positions[j] = np.nan
            row = HandFeatureStream(side, spec).update(
                dataclasses.replace(frame, positions=positions))
            assert np.isnan(row).all() == (name in required), (side, name)
    assert set(spec.required_joints(features.SIDES)) == \
        set(spec.required_joints('left')) | set(spec.required_joints('right'))


def test_wrist_angles_are_the_forearm_in_the_hand_frame_and_ignore_the_arm_pose():
    spec = HandFeatureSpec(groups=('forearm', 'hand', 'thumb', 'wrist_angles'))
    skeleton = make_body(40, seed=2)
    for side in features.SIDES:
        rows = hand_features(skeleton, side, spec)
        forearm, hand, thumb, angles = rows[:, 0:3], rows[:, 3:6], rows[:, 6:9], rows[:, 9:12]
        across = thumb - (thumb * hand).sum(1, keepdims=True) * hand
        across /= np.linalg.norm(across, axis=1, keepdims=True)
        np.testing.assert_allclose(angles[:, 0], (forearm * hand).sum(1), atol=1e-12)
        np.testing.assert_allclose(angles[:, 1], (forearm * across).sum(1), atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(angles, axis=1), 1.0, atol=1e-12)
    # A rigid turn of the whole arm about the shoulder leaves the wrist's own angles alone,
    # while the root-frame directions change.
    turned = kinect.SensorSkeleton(skeleton.times, skeleton.positions.copy(),
                                   skeleton.orientations, skeleton.tracking)
    arm = [J[n + 'Right'] for n in ('Elbow', 'Wrist', 'Hand', 'Thumb')]
    shoulder = skeleton.positions[:, J['ShoulderRight']][:, None]
    turn = Rotation.from_euler('xz', [0.7, -0.4])
    turned.positions[:, arm] = shoulder + turn.apply(
        (skeleton.positions[:, arm] - shoulder).reshape(-1, 3)).reshape(-1, len(arm), 3)
    before = hand_features(skeleton, 'right', spec)
    after = hand_features(turned, 'right', spec)
    np.testing.assert_allclose(after[:, 9:12], before[:, 9:12], atol=1e-9)
    assert np.abs(after[:, 0:3] - before[:, 0:3]).max() > 0.1


def test_wrist_angles_need_the_thumb_and_a_wrist_flexion_moves_them():
    spec = HandFeatureSpec(groups=('wrist_angles',))
    assert 'ThumbRight' in spec.required_joints('right')
    skeleton = make_body(2, seed=1)
    bent = kinect.SensorSkeleton(skeleton.times, skeleton.positions.copy(),
                                 skeleton.orientations, skeleton.tracking)
    # Flex the hand (and the rigid thumb with it) by 30 degrees about the palm normal.
    wrist = skeleton.positions[:, J['WristRight']][:, None]
    hand_joints = [J['HandRight'], J['ThumbRight']]
    offsets = skeleton.positions[:, hand_joints] - wrist
    hand_dir = offsets[:, 0] / np.linalg.norm(offsets[:, 0], axis=1, keepdims=True)
    normal = np.cross(hand_dir, offsets[:, 1])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    for t in range(2):
        flex = Rotation.from_rotvec(np.radians(30) * normal[t])
        bent.positions[t, hand_joints] = wrist[t] + flex.apply(offsets[t])
    before = hand_features(skeleton, 'right', spec)
    after = hand_features(bent, 'right', spec)
    # The forearm, seen from the hand, turns by the flexion angle.
    cosine = (before * after).sum(1)
    np.testing.assert_allclose(cosine, np.cos(np.radians(30)), atol=1e-9)
