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
Tests of the pure synthesis core (no rclpy): gathering, stamp checks, faults and fallback.

The model is a real HierarchicalHMM fitted on the synthetic chains of
:mod:`finger_synth.evaluation.synthetic`, sized to the
default hand features, so every number goes through the real feature stream and estimator.
"""

import dataclasses
import math

from finger_synth.evaluation.synthetic import make_synthetic_hhmm, waving_frames
from finger_synth.learn.features import HandFeatureSpec
from finger_synth.learn.model import FingerModel
from finger_synth.learn.readout_defaults import READOUT
from finger_synth.motion.finger_angles import joint_names
from finger_synth.sensor.kinect import JOINT_INDEX
from finger_synth.sensor.tf_layout import frame_from_transforms, skeleton_transforms
from finger_synth.synthesis.body import NoticeKind
from finger_synth.synthesis.easing import Fallback, Mode, OutputShaper, ShaperConfig
from finger_synth.synthesis.gathering import FrameAssembler, parse_body_frame, StampedTransform
from finger_synth.synthesis.joint_limits import read_joint_limits, UrdfLimitError
from finger_synth.synthesis.status import (LEVEL_OK, LEVEL_WARN, stamp_text, status_fields,
                                           StatusThrottle)
from finger_synth.synthesis.synthesizer import (FingerSynthesizer, required_tf_joints,
                                                SynthesisConfig)

import numpy as np
import pytest
from ros_test_support import core_estimates

RATE = 30.0
BASE_NS = 1_700_000_000 * 10**9
SIDES = ('left', 'right')
REQUIRED = required_tf_joints(HandFeatureSpec(), SIDES)


@pytest.fixture(scope='module')
def model():
    spec = HandFeatureSpec()
    hands = {side: make_synthetic_hhmm(5, 8, n_hand=spec.n_features, seed=seed)
             for seed, side in enumerate(SIDES)}
    return FingerModel(hands=hands, feature_spec=spec.to_dict(),
                       joint_names={side: joint_names(side) for side in SIDES})


def stamp_of(frame) -> int:
    return BASE_NS + int(round(frame.time * 1e9))


def message(frame, stamp_ns=None, drop=(), nan=(), prefix='', sensor_frame='kinect_sensor'):
    """Return one TF message's StampedTransforms for a frame, joints in ``drop`` left out."""
    stamp_ns = stamp_of(frame) if stamp_ns is None else stamp_ns
    out = []
    for parent, child, translation, rotation in skeleton_transforms(
            frame, sensor_frame, prefix):
        joint = parse_body_frame(child, prefix)[0]
        if joint in drop:
            continue
        if joint in nan:
            translation = np.full(3, np.nan)
        out.append(StampedTransform(stamp_ns, parent, child, translation, rotation))
    return out


def as_received(frame):
    """Return the frame as the node sees it: via the bridge's TF layout, time from the stamp."""
    plain = [(t.parent, t.child, t.translation, t.rotation) for t in message(frame)]
    return frame_from_transforms(plain, frame.body_id, time=stamp_of(frame) * 1e-9)


def reference(model, frames, side, output=READOUT['output']):
    """Return the core estimator on the frames as the node receives them (one hand)."""
    return core_estimates(model, [as_received(f) for f in frames], (side,), output)


def run(synth, frames, **kwargs):
    results, notices = [], []
    for frame in frames:
        step = synth.process(message(frame, **kwargs), stamp_of(frame))
        results += step.results
        notices += step.notices
    return results, notices


# -- gathering -----------------------------------------------------------------------------
def test_parse_body_frame_accepts_joint_frames_only():
    assert parse_body_frame('wrist_right_1') == ('wrist_right', 1)
    assert parse_body_frame('p/spine_base_12', 'p/') == ('spine_base', 12)
    for name in ('lh_index_pip', 'wrist_right_x', 'wrist_right', 'kinect_sensor', 'knee_1',
                 'p/wrist_right_1'):
        assert parse_body_frame(name) is None, name
    assert parse_body_frame('wrist_right_1', 'p/') is None


# Digits str.isdigit takes but int refuses or reads as another frame, more digits than int
# converts, and an id no body_ids parameter (int64) can name.
ODD_BODY_NAMES = ['wrist_right_\u00b2', 'wrist_right_\u0663', 'wrist_right_' + '9' * 5000,
                  'wrist_right_' + '9' * 30, 'wrist_right_9223372036854775808']


@pytest.mark.parametrize('name', ODD_BODY_NAMES, ids=lambda n: repr(n[-8:]))
def test_frame_names_without_a_plain_body_id_are_not_body_frames(name):
    from finger_synth.sensor.tf_layout import parse_joint_frame
    assert parse_body_frame(name) is None and parse_joint_frame(name) is None
    assert parse_body_frame('wrist_right_9223372036854775807') == ('wrist_right', 2 ** 63 - 1)


def test_an_odd_frame_name_does_not_cost_the_bodies_of_its_message(model):
    frame = waving_frames(1, seed=1)[0]
    odd = [StampedTransform(stamp_of(frame), 'kinect_sensor', name, np.zeros(3),
                            np.array([0.0, 0.0, 0.0, 1.0])) for name in ODD_BODY_NAMES]
    step = FingerSynthesizer(model, SynthesisConfig()).process(message(frame) + odd,
                                                               stamp_of(frame))
    assert [r.body_id for r in step.results] == [1]
    assert not [n for n in step.notices if n.kind is NoticeKind.BAD_INPUT]


def test_assembler_rebuilds_the_frame_and_ignores_other_frames():
    frame = waving_frames(3, seed=1)[2]
    assembler = FrameAssembler(required_joints=REQUIRED)
    stamp = stamp_of(frame)
    foreign = [StampedTransform(stamp, 'wrist_right_1', 'rh_index_pip_link', np.zeros(3),
                                np.array([0.0, 0.0, 0.0, 1.0])),
               StampedTransform(stamp, 'map', 'kinect_sensor', np.zeros(3),
                                np.array([0.0, 0.0, 0.0, 1.0]))]
    ready = assembler.add(message(frame) + foreign)
    assert len(ready) == 1 and ready[0].complete
    np.testing.assert_allclose(ready[0].frame.positions, frame.positions, atol=1e-12)
    assert ready[0].frame.time == pytest.approx(stamp * 1e-9)
    assert ready[0].body_id == 1 and ready[0].stamp_ns == stamp


def test_assembler_waits_for_missing_joints_then_hands_the_frame_on():
    frames = waving_frames(3, seed=2)
    assembler = FrameAssembler(required_joints=REQUIRED)
    assert assembler.add(message(frames[0], drop={'wrist_right'})) == []
    assert assembler.pending_stamp(1) == stamp_of(frames[0])
    # The rest of the same stamp completes it.
    rest = [t for t in message(frames[0]) if t.child == 'wrist_right_1']
    ready = assembler.add(rest)
    assert [f.complete for f in ready] == [True]
    # A newer stamp hands an incomplete frame on as it is, then the newer one.
    assembler.add(message(frames[1], drop={'elbow_left'}))
    ready = assembler.add(message(frames[2]))
    assert [(f.stamp_ns, f.complete) for f in ready] == [(stamp_of(frames[1]), False),
                                                         (stamp_of(frames[2]), True)]
    assert np.isnan(ready[0].frame.positions[JOINT_INDEX['ElbowLeft']]).all()
    assembler.add(message(frames[2], stamp_ns=stamp_of(frames[2]) + 1, drop={'thumb_left'}))
    assert [f.complete for f in assembler.flush(1)] == [False]
    assert assembler.flush(1) == []


def test_required_joints_come_from_the_feature_spec_thumbs_included():
    spec = HandFeatureSpec()
    assert {'thumb_left', 'thumb_right', 'hand_right', 'shoulder_left'} \
        <= required_tf_joints(spec, SIDES)
    right = required_tf_joints(spec, ('right',))
    assert 'thumb_right' in right and 'thumb_left' not in right
    no_thumb = HandFeatureSpec(groups=('upper_arm', 'forearm', 'hand'), root_lateral='hips')
    assert required_tf_joints(no_thumb, ('right',)) == {
        'spine_base', 'spine_shoulder', 'hip_left', 'hip_right', 'shoulder_right',
        'elbow_right', 'wrist_right', 'hand_right'}


def per_joint(frame, order='sdk', seed=0):
    """Split a frame's TF message into one message per joint, in SDK or a shuffled order."""
    transforms = message(frame)
    if order == 'random':
        rng = np.random.default_rng(seed)
        transforms = [transforms[i] for i in rng.permutation(len(transforms))]
    return [[t] for t in transforms]


@pytest.mark.parametrize('order', ['sdk', 'random'])
def test_a_frame_split_one_joint_per_message_is_tracked_like_a_whole_one(model, order):
    frames = waving_frames(30, seed=4)
    whole, _ = run(FingerSynthesizer(model, SynthesisConfig()), frames)
    synth = FingerSynthesizer(model, SynthesisConfig())
    results, notices = [], []
    for i, frame in enumerate(frames):
        for piece in per_joint(frame, order, seed=i):
            step = synth.process(piece, stamp_of(frame))
            results += step.results
            notices += step.notices
    assert [n.kind for n in notices] == [NoticeKind.NEW_BODY]
    assert [r.stamp_ns for r in results] == [stamp_of(f) for f in frames]
    assert all(h.mode is Mode.TRACKING for r in results for h in r.hands.values())
    np.testing.assert_array_equal(np.array([r.positions for r in results]),
                                  np.array([r.positions for r in whole]))


def test_assembler_filters_bodies_and_uses_the_prefix():
    a = waving_frames(1, body_id=3)[0]
    b = waving_frames(1, body_id=4, lateral=1.0)[0]
    assembler = FrameAssembler(prefix='h/', required_joints=REQUIRED,
                               body_ids=[4])
    ready = assembler.add(message(a, prefix='h/') + message(b, prefix='h/') + message(b))
    assert [f.body_id for f in ready] == [4]
    np.testing.assert_allclose(ready[0].frame.positions, b.positions, atol=1e-12)
    with pytest.raises(ValueError, match='unknown joint'):
        FrameAssembler(required_joints=['wrist'])


def test_joint_frames_under_another_parent_are_ignored_and_reported(model):
    frame = waving_frames(1)[0]
    synth = FingerSynthesizer(model, SynthesisConfig(sensor_frame='camera_link'))
    step = synth.process(message(frame), stamp_of(frame))
    assert step.results == []
    (notice,) = step.notices
    assert notice.kind is NoticeKind.BAD_INPUT
    assert "'kinect_sensor' (25)" in notice.detail and "'camera_link'" in notice.detail
    step = synth.process(message(frame, sensor_frame='camera_link'), stamp_of(frame))
    assert [r.body_id for r in step.results] == [1] and len(step.notices) == 1


def test_assembler_survives_broken_quaternions():
    frame = waving_frames(1)[0]
    broken = [t._replace(rotation=np.zeros(4)) if t.child == 'elbow_right_1' else t
              for t in message(frame)]
    broken[0] = broken[0]._replace(rotation=np.full(4, np.nan))
    ready = FrameAssembler(required_joints=REQUIRED).add(broken)
    np.testing.assert_allclose(ready[0].frame.positions, frame.positions, atol=1e-12)


# -- output shaping ------------------------------------------------------------------------
def test_shaper_holds_then_eases_to_the_relaxed_pose_then_recovers():
    rng = np.random.default_rng(0)
    relaxed = rng.normal(size=4)
    estimate = rng.normal(size=4)
    config = ShaperConfig(fallback=Fallback.EASE, fallback_time_constant=0.2, hold_time=0.1)
    shaper = OutputShaper(relaxed, config)
    pose, mode = shaper.update(estimate, True, 0.0)
    np.testing.assert_array_equal(pose, estimate)
    assert mode is Mode.TRACKING
    pose, mode = shaper.update(np.full(4, np.nan), False, 0.05)
    np.testing.assert_array_equal(pose, estimate)
    assert mode is Mode.HELD
    times = np.arange(0.2, 1.0, 1 / RATE)
    for t in times:
        pose, mode = shaper.update(np.full(4, np.nan), False, t)
        assert mode is Mode.FALLBACK
    # Exponential ease measured from the last held pose (at t = 0.05).
    remaining = math.exp(-(times[-1] - 0.05) / 0.2)
    np.testing.assert_allclose(pose - relaxed, (estimate - relaxed) * remaining, rtol=1e-9)
    # Valid input again: starts at the fallback pose, converges to the estimate.
    before = pose
    first, mode = shaper.update(estimate, True, times[-1] + 1 / RATE)
    assert mode is Mode.TRACKING
    assert np.linalg.norm(first - before) < np.linalg.norm(estimate - before)
    for t in times[-1] + np.arange(2, 60) / RATE:
        pose, _ = shaper.update(estimate, True, t)
    np.testing.assert_allclose(pose, estimate, atol=1e-6)


@pytest.mark.parametrize('policy', [Fallback.HOLD, Fallback.ZERO])
def test_shaper_hold_and_zero_policies(policy):
    shaper = OutputShaper(np.ones(3), ShaperConfig(fallback=policy, hold_time=0.0))
    shaper.update(np.array([0.1, 0.2, 0.3]), True, 0.0)
    pose, mode = shaper.fall_back(1.0)
    assert mode is Mode.FALLBACK
    expected = np.zeros(3) if policy is Fallback.ZERO else np.array([0.1, 0.2, 0.3])
    np.testing.assert_array_equal(pose, expected)


def test_shaper_smoothing_is_frame_rate_independent():
    target = np.array([1.0, -1.0])

    def after(rate):
        shaper = OutputShaper(np.zeros(2), ShaperConfig(smoothing_time_constant=0.1))
        shaper.update(np.zeros(2), True, 0.0)
        for k in range(1, int(rate * 0.3) + 1):
            pose, _ = shaper.update(target, True, k / rate)
        return pose

    np.testing.assert_allclose(after(30.0), after(90.0), rtol=1e-9)
    np.testing.assert_allclose(after(30.0), target * (1 - math.exp(-3.0)), rtol=1e-9)


def test_shaper_config_refuses_bad_values():
    with pytest.raises(ValueError, match='hold_time'):
        ShaperConfig(hold_time=-1.0)
    with pytest.raises(ValueError):
        ShaperConfig(fallback='explode')
    with pytest.raises(ValueError, match='relaxed_pose'):
        OutputShaper(np.array([np.nan]))


# -- the synthesizer -----------------------------------------------------------------------
def test_outputs_equal_the_core_estimator_one_per_frame(model):
    frames = waving_frames(40, seed=3)
    synth = FingerSynthesizer(model, SynthesisConfig())
    results, notices = run(synth, frames)
    assert [n.kind for n in notices] == [NoticeKind.NEW_BODY]
    assert [r.stamp_ns for r in results] == [stamp_of(f) for f in frames]
    assert results[0].names == joint_names('left') + joint_names('right')
    got = np.array([r.positions for r in results])
    expected = np.concatenate([reference(model, frames, s) for s in SIDES], axis=1)
    np.testing.assert_array_equal(got, expected)
    assert all(h.mode is Mode.TRACKING for r in results for h in r.hands.values())


def test_one_hand_and_mixture_output(model):
    frames = waving_frames(15, seed=4)
    synth = FingerSynthesizer(model, SynthesisConfig(hands='right',
                                                     estimator_output='mixture'))
    results, _ = run(synth, frames)
    assert results[0].names == joint_names('right')
    np.testing.assert_array_equal(np.array([r.positions for r in results]),
                                  reference(model, frames, 'right', output='mixture'))


def test_bodies_are_independent(model):
    a = waving_frames(20, body_id=1, seed=5)
    b = waving_frames(20, body_id=2, lateral=1.0, seed=6)
    synth = FingerSynthesizer(model, SynthesisConfig())
    by_body = {1: [], 2: []}
    for fa, fb in zip(a, b):
        step = synth.process(message(fa) + message(fb), stamp_of(fa))
        for r in step.results:
            by_body[r.body_id].append(r.positions)
    for body, frames in ((1, a), (2, b)):
        expected = np.concatenate([reference(model, frames, s) for s in SIDES], axis=1)
        # Two bodies' hands run as one array step (learn.estimator_batch): equal to rounding.
        np.testing.assert_allclose(np.array(by_body[body]), expected, rtol=0, atol=1e-12)


def test_max_bodies_and_body_filter(model):
    frames = [waving_frames(1, body_id=i, lateral=i)[0] for i in (1, 2, 3)]
    synth = FingerSynthesizer(model, SynthesisConfig(max_bodies=2))
    step = synth.process([t for f in frames for t in message(f, stamp_ns=BASE_NS)], BASE_NS)
    assert sorted(r.body_id for r in step.results) == [1, 2]
    assert NoticeKind.TOO_MANY_BODIES in [n.kind for n in step.notices]
    synth = FingerSynthesizer(model, SynthesisConfig(body_ids=(3,)))
    step = synth.process([t for f in frames for t in message(f, stamp_ns=BASE_NS)], BASE_NS)
    assert [r.body_id for r in step.results] == [3]


def test_out_of_order_and_duplicate_frames_are_dropped_without_side_effects(model):
    frames = waving_frames(20, seed=7)
    synth = FingerSynthesizer(model, SynthesisConfig())
    results, kinds = [], []
    for i, frame in enumerate(frames):
        step = synth.process(message(frame), stamp_of(frame))
        results += step.results
        if i in (5, 12):
            late = synth.process(message(frames[i - 2]), stamp_of(frame))
            again = synth.process(message(frame), stamp_of(frame))
            assert late.results == [] and again.results == []
            kinds += [n.kind for n in late.notices + again.notices]
    assert kinds == [NoticeKind.OUT_OF_ORDER, NoticeKind.DUPLICATE] * 2
    expected = np.concatenate([reference(model, frames, s) for s in SIDES], axis=1)
    np.testing.assert_array_equal(np.array([r.positions for r in results]), expected)


def test_restart_resets_the_body_cleanly(model):
    first = waving_frames(30, seed=8, start_time=100.0)
    second = waving_frames(20, seed=9, start_time=0.0)
    synth = FingerSynthesizer(model, SynthesisConfig())
    run(synth, first)
    results, notices = run(synth, second)
    assert NoticeKind.RESTART in [n.kind for n in notices]
    fresh, _ = run(FingerSynthesizer(model, SynthesisConfig()), second)
    np.testing.assert_array_equal(np.array([r.positions for r in results]),
                                  np.array([r.positions for r in fresh]))


def test_nan_and_missing_joints_hold_then_fall_back_then_recover(model):
    frames = waving_frames(60, seed=10)
    config = SynthesisConfig(shaper=ShaperConfig(hold_time=0.1, fallback_time_constant=0.2))
    synth = FingerSynthesizer(model, config)
    results, modes = [], []
    for i, frame in enumerate(frames):
        if 10 <= i < 25:
            msg = message(frame, nan={'wrist_right'}) if i % 2 else \
                message(frame, drop={'wrist_right'})
        else:
            msg = message(frame)
        step = synth.process(msg, stamp_of(frame))
        results += step.results
    step = synth.tick(stamp_of(frames[-1]) + 10**6)
    results += step.results
    assert [r.stamp_ns for r in results] == [stamp_of(f) for f in frames]
    modes = [r.hands['right'].mode for r in results]
    assert set(modes[:10]) == {Mode.TRACKING}
    assert modes[10:13] == [Mode.HELD] * 3  # 0.1 s at 30 Hz
    assert set(modes[13:25]) == {Mode.FALLBACK}
    assert set(modes[25:]) == {Mode.TRACKING}
    right = slice(20, 40)
    held = np.array([r.positions[right] for r in results[10:13]])
    np.testing.assert_array_equal(held, np.tile(results[9].positions[right], (3, 1)))
    relaxed = synth.bodies[1].hands['right'].shaper.relaxed_pose
    distance = [np.linalg.norm(r.positions[right] - relaxed) for r in results[12:25]]
    assert all(b < a for a, b in zip(distance, distance[1:]))
    # The left hand never lost its joints.
    assert {r.hands['left'].mode for r in results} == {Mode.TRACKING}
    level, _, values = status_fields(results[15], 0.001)
    assert level == LEVEL_WARN and ('right.mode', 'fallback') in values


def test_lost_body_eases_then_is_dropped_and_comes_back_fresh(model):
    frames = waving_frames(20, seed=11)
    config = SynthesisConfig(lost_timeout=0.2, drop_timeout=1.0)
    synth = FingerSynthesizer(model, config)
    run(synth, frames)
    last = stamp_of(frames[-1])
    lost, kinds = [], []
    for k in range(1, 40):
        step = synth.tick(last + int(k * 1e9 / RATE))
        lost += step.results
        kinds += [n.kind for n in step.notices]
    assert kinds == [NoticeKind.LOST, NoticeKind.DROPPED]
    assert lost and all(r.lost for r in lost)
    assert all(h.mode is Mode.FALLBACK for r in lost for h in r.hands.values())
    assert all(b.stamp_ns > a.stamp_ns for a, b in zip(lost, lost[1:]))
    relaxed = np.concatenate([synth_hand_relaxed(model, s) for s in SIDES])
    gaps = [np.linalg.norm(r.positions - relaxed) for r in lost]
    assert gaps[-1] < 0.1 * gaps[0]
    assert synth.bodies == {}
    again = waving_frames(10, seed=12, start_time=frames[-1].time + 2.0)
    results, notices = run(synth, again)
    assert notices[0].kind is NoticeKind.NEW_BODY
    expected = np.concatenate([reference(model, again, s) for s in SIDES], axis=1)
    np.testing.assert_array_equal(np.array([r.positions for r in results]), expected)


def test_a_clock_at_0_skips_input_and_the_body_starts_when_the_clock_runs(model):
    # use_sim_time: the node's clock reads 0 until the first /clock; a bag's TF may come first.
    frames = waving_frames(12, seed=15)
    synth = FingerSynthesizer(model, SynthesisConfig(lost_timeout=0.2, drop_timeout=1.0))
    early = synth.process(message(frames[0]), 0)
    assert early.results == [] and [n.kind for n in early.notices] == [NoticeKind.NO_CLOCK]
    assert 'use_sim_time' in early.notices[0].detail
    assert synth.tick(0).notices == [] and synth.bodies == {}
    # Once the clock runs, the body starts on its next frame and is not dropped at a tick.
    results, notices = run(synth, frames[1:])
    assert [n.kind for n in notices] == [NoticeKind.NEW_BODY] and len(results) == 11
    assert synth.tick(stamp_of(frames[-1]) + 10_000_000).notices == []
    assert list(synth.bodies) == [frames[0].body_id]


def test_next_tick_is_when_tick_has_work_and_not_before(model):
    frames = waving_frames(10, seed=14)
    config = SynthesisConfig(lost_timeout=0.2, drop_timeout=0.5, incomplete_wait=0.05)
    synth = FingerSynthesizer(model, config)
    period = int(1e9 / RATE)
    assert synth.next_tick_ns(0, period) is None  # no body, nothing waiting
    run(synth, frames[:-1])
    last = stamp_of(frames[-2])
    assert synth.next_tick_ns(last, period) == last + 200_000_000
    # A frame that misses a joint waits incomplete_wait, from its arrival, for the joint.
    arrival = stamp_of(frames[-1])
    assert not synth.process(message(frames[-1], drop={'wrist_right'}), arrival).results
    assert synth.next_tick_ns(arrival, period) == arrival + 50_000_000
    step = synth.tick(arrival + 50_000_000 - 1)
    assert not step.results and not step.notices
    assert [r.stamp_ns for r in synth.tick(arrival + 50_000_000).results] == [arrival]
    lost_at = arrival + 200_000_000
    assert synth.next_tick_ns(arrival + 60_000_000, period) == lost_at
    step = synth.tick(lost_at - 1)
    assert not step.results and not step.notices
    step = synth.tick(lost_at)
    assert [n.kind for n in step.notices] == [NoticeKind.LOST] and step.results[0].lost
    # Lost: a fallback frame every period, then the drop exactly at drop_timeout.
    assert synth.next_tick_ns(lost_at, period) == lost_at + period
    drop_at = arrival + 500_000_000
    assert synth.next_tick_ns(drop_at - period // 2, period) == drop_at
    assert [n.kind for n in synth.tick(drop_at - 1).notices] == []
    assert [n.kind for n in synth.tick(drop_at).notices] == [NoticeKind.DROPPED]
    assert synth.next_tick_ns(drop_at, period) is None


def synth_hand_relaxed(model, side):
    hhmm = model.hands[side]
    return hhmm.means_[:, -20:].mean(axis=0)


def test_a_gap_restarts_the_streams_and_estimators(model):
    frames = waving_frames(40, seed=13)
    synth = FingerSynthesizer(model, SynthesisConfig(lost_timeout=0.2))
    run(synth, frames[:20])
    results, notices = run(synth, frames[30:])
    assert [n.kind for n in notices][:1] == [NoticeKind.GAP_RESET]
    fresh = np.concatenate([reference(model, frames[30:], s) for s in SIDES], axis=1)
    got = np.array([r.positions for r in results])
    np.testing.assert_array_equal(got, fresh)


def test_joint_limits_clip_the_output(model, tmp_path):
    names = joint_names('right')
    urdf = tmp_path / 'hand.urdf'
    joints = ''.join(f'<joint name="{n}" type="revolute"><limit lower="-0.1" upper="0.1" '
                     f'effort="1" velocity="1"/></joint>' for n in names)
    urdf.write_text(f'<robot name="h"><joint name="fixed" type="fixed"/>{joints}</robot>')
    limits = read_joint_limits(urdf)
    assert set(limits) == set(names) and limits[names[0]] == (-0.1, 0.1)
    frames = waving_frames(10, seed=14)
    synth = FingerSynthesizer(model, SynthesisConfig(hands='right', joint_limits=limits))
    results, _ = run(synth, frames)
    got = np.array([r.positions for r in results])
    np.testing.assert_array_equal(got, np.clip(reference(model, frames, 'right'), -0.1, 0.1))


def test_bad_urdf_names_the_file(tmp_path):
    bad = tmp_path / 'bad.urdf'
    bad.write_text('<robot><joint name="j" type="revolute"><limit lower="a"/></joint></robot>')
    with pytest.raises(UrdfLimitError, match="bad.urdf: joint 'j'"):
        read_joint_limits(bad)
    with pytest.raises(UrdfLimitError, match='missing.urdf'):
        read_joint_limits(tmp_path / 'missing.urdf')
    (tmp_path / 'broken.urdf').write_text('<robot>')
    with pytest.raises(UrdfLimitError, match='not valid XML'):
        read_joint_limits(tmp_path / 'broken.urdf')


def test_config_refuses_bad_values_and_models_without_the_hand(model):
    for kwargs in ({'hands': 'three'}, {'estimator_output': 'best'}, {'lost_timeout': 0.0},
                   {'drop_timeout': 0.1, 'lost_timeout': 0.2}, {'max_bodies': 0},
                   {'body_ids': (1, -1)}):
        with pytest.raises(ValueError):
            SynthesisConfig(**kwargs)
    one_handed = dataclasses.replace(model, hands={'left': model.hands['left']})
    with pytest.raises(ValueError, match='no right hand'):
        FingerSynthesizer(one_handed, SynthesisConfig(hands='both'))


@pytest.mark.parametrize('period', [-1.0, float('nan'), float('inf')])
def test_a_warn_period_that_cannot_throttle_is_refused_by_name(period):
    from finger_synth.synthesis.parameters import config_from_parameters, PARAMETERS
    values = dict({name: default for name, (default, _) in PARAMETERS.items()},
                  body_ids=[], warn_period=period)
    with pytest.raises(ValueError, match='warn_period must be a finite number >= 0 s'):
        config_from_parameters(values, 'both', {})


@pytest.mark.parametrize('rate', [0.0, -30.0, float('nan'), 1e9, float('inf')])
def test_a_fallback_rate_out_of_range_is_refused_by_name(rate):
    from finger_synth.synthesis.parameters import config_from_parameters, PARAMETERS
    values = dict({name: default for name, (default, _) in PARAMETERS.items()},
                  body_ids=[], fallback_rate=rate)
    with pytest.raises(ValueError, match=r'fallback_rate must be > 0 and <= 1000 Hz'):
        config_from_parameters(values, 'both', {})


def test_status_fields_report_the_estimate(model):
    frames = waving_frames(5, seed=15)
    results, _ = run(FingerSynthesizer(model, SynthesisConfig()), frames)
    level, message, values = status_fields(results[-1], 0.0025)
    keys = dict(values)
    assert level == LEVEL_OK and message == 'left tracking, right tracking'
    assert keys['latency_ms'] == '2.500'
    estimate = results[-1].hands['left'].estimate
    assert keys['left.phase'] == f'P{estimate.phase + 1}'
    assert keys['left.submodel'] == str(estimate.submodel)
    assert float(keys['right.progress']) == pytest.approx(
        results[-1].hands['right'].estimate.progress, abs=1e-4)
    assert {'stamp', 'lost', 'left.log_likelihood', 'right.label', 'right.valid'} <= set(keys)
    # The stamp is exact: seconds and nanoseconds as integers, no float on the way.
    sec, nanosec = keys['stamp'].split('.')
    assert int(sec) * 10**9 + int(nanosec) == results[-1].stamp_ns == stamp_of(frames[-1])
    assert stamp_text(1_700_000_000_123_456_789) == '1700000000.123456789'
    assert stamp_text(5) == '0.000000005'


def test_status_goes_out_at_its_rate_and_at_once_on_a_mode_change(model):
    results, _ = run(FingerSynthesizer(model, SynthesisConfig()), waving_frames(4, seed=17))
    first, second, third, fourth = results
    throttle = StatusThrottle(10.0)
    assert throttle.due(first, 0.0)
    assert not throttle.due(second, 0.05)  # within the period, same modes
    held = dataclasses.replace(third, hands={**third.hands, 'left': dataclasses.replace(
        third.hands['left'], mode=Mode.HELD)})
    assert throttle.due(held, 0.06)  # a mode change goes out at once
    assert throttle.due(fourth, 0.07)  # back to tracking: a change again
    assert not throttle.due(fourth, 0.1) and throttle.due(fourth, 0.17)
    assert throttle.due(dataclasses.replace(fourth, body_id=2), 0.171)  # per body
    throttle.forget(1)
    assert throttle.due(fourth, 0.172)
    every = StatusThrottle(0.0)
    assert all(every.due(first, 0.0) for _ in range(3))
    with pytest.raises(ValueError, match='status_rate'):
        StatusThrottle(-1.0)


def test_frame_from_transforms_round_trip_of_the_test_figure():
    # Guards the helper the other tests lean on: the figure survives the bridge's TF layout.
    frame = waving_frames(2, seed=16)[1]
    plain = [(t.parent, t.child, t.translation, t.rotation) for t in message(frame)]
    back = frame_from_transforms(plain, 1)
    np.testing.assert_allclose(back.positions, frame.positions, atol=1e-12)
