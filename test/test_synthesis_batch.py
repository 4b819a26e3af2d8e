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

"""All bodies of a stamp in one step: the same outputs as body by body."""

import dataclasses
from types import SimpleNamespace

from finger_synth.evaluation.synthetic import make_synthetic_hhmm, waving_frames
from finger_synth.learn.features import HandFeatureSpec
from finger_synth.learn.model import FingerModel
from finger_synth.motion.finger_angles import joint_names
from finger_synth.synthesis import body as body_module
from finger_synth.synthesis.body import begin_bodies, NoticeKind
from finger_synth.synthesis.gathering import AssembledFrame
from finger_synth.synthesis.synthesizer import FingerSynthesizer, SynthesisConfig
import numpy as np
import pytest
from test_synthesis_core import message, SIDES, stamp_of

PERIOD_NS = 33_333_333
N_FRAMES = 90


@pytest.fixture(scope='module')
def model():
    # Full covariances, broad enough that many frames take the all-state path (and some not).
    spec = HandFeatureSpec()
    hands = {side: make_synthetic_hhmm(6, 10, n_hand=spec.n_features, seed=seed,
                                       covariance_type='full', reg_abs=0.1)
             for seed, side in enumerate(SIDES)}
    return FingerModel(hands=hands, feature_spec=spec.to_dict(),
                       joint_names={side: joint_names(side) for side in SIDES})


def hostile_stream():
    """
    Per frame index, the messages of every body present and the messages sent after them.

    Body 2 appears late, body 3 vanishes (lost, then dropped), body 4 has NaN joints, then
    joints missing (incomplete frames that wait for the next stamp), body 1 restarts (its
    stamps jump back 2 s) and sends one duplicate, body 2 leaves a gap (gap reset).
    """
    bodies = {b: waving_frames(N_FRAMES, body_id=b, lateral=0.7 * b, seed=b) for b in (1, 2, 3, 4)}
    stream = []
    for k in range(N_FRAMES):
        messages, after = [], []
        for body_id, frames in bodies.items():
            frame = frames[k]
            stamp = stamp_of(frame)
            if body_id == 2 and (k < 10 or 55 <= k < 65):
                continue
            if body_id == 3 and k >= 40:
                continue
            if body_id == 1 and k >= 50:
                stamp -= 2 * 10**9
            kwargs = {}
            if body_id == 4 and 20 <= k < 26:
                kwargs['nan'] = ('wrist_left', 'elbow_right')
            if body_id == 4 and 30 <= k < 33:
                kwargs['drop'] = ('thumb_right',)
            messages.append(message(frame, stamp, **kwargs))
            if body_id == 1 and k == 15:
                after.append(message(frame, stamp))
        stream.append((messages, after))
    return stream


def run(model, stream, layout):
    synth = FingerSynthesizer(model, SynthesisConfig(max_bodies=6, drop_timeout=1.0))
    results, notices = [], []
    for k, (messages, after) in enumerate(stream):
        receive_ns = (k + 1) * PERIOD_NS  # a node clock at 0 has not started
        batches = [sum(messages, [])] if layout == 'frame' else messages
        for transforms in batches + after:
            step = synth.process(transforms, receive_ns)
            results += step.results
            notices += step.notices
        step = synth.tick(receive_ns + PERIOD_NS // 2)
        results += step.results
        notices += step.notices
    return results, notices


def test_one_step_for_all_bodies_equals_body_by_body(model, monkeypatch):
    batch_sizes = []
    original = body_module.filter_hands

    def counted(estimators, hand_frames):
        batch_sizes.append(len(hand_frames))
        return original(estimators, hand_frames)

    monkeypatch.setattr(body_module, 'filter_hands', counted)
    stream = hostile_stream()
    per_body, per_body_notices = run(model, stream, 'body')
    assert batch_sizes == []  # one body per call: nothing to share
    batched, batched_notices = run(model, stream, 'frame')
    assert max(batch_sizes) >= 3 and len(batch_sizes) > 50  # the shared path ran
    kinds = {n.kind for n in batched_notices}
    assert {NoticeKind.NEW_BODY, NoticeKind.RESTART, NoticeKind.GAP_RESET, NoticeKind.INVALID,
            NoticeKind.LOST, NoticeKind.DROPPED, NoticeKind.DUPLICATE} <= kinds
    assert batched_notices == per_body_notices
    assert [(r.body_id, r.stamp_ns, r.lost) for r in batched] == \
        [(r.body_id, r.stamp_ns, r.lost) for r in per_body]
    for a, b in zip(batched, per_body):
        assert {s: h.mode for s, h in a.hands.items()} == {s: h.mode for s, h in b.hands.items()}
        np.testing.assert_allclose(a.positions, b.positions, rtol=0, atol=1e-12)
        for side, hand in a.hands.items():
            if hand.estimate is not None:
                other = b.hands[side].estimate
                assert (hand.estimate.phase, hand.estimate.submodel) == \
                    (other.phase, other.submodel)
                np.testing.assert_allclose(hand.estimate.phase_posterior,
                                           other.phase_posterior, rtol=0, atol=1e-12)


@pytest.mark.parametrize('covariance_type', ['full', 'diag', 'tied', 'tied_phase'])
def test_all_state_emissions_of_several_frames_equal_one_by_one(covariance_type):
    hhmm = make_synthetic_hhmm(4, 6, n_hand=5, n_finger=3, seed=2,
                               covariance_type=covariance_type)
    rng = np.random.default_rng(7)
    frames = hhmm.means_[rng.integers(0, hhmm.n_states_, 6), :5] + rng.normal(size=(6, 5))
    single = np.array([hhmm.emission_log_likelihood(h) for h in frames])
    together = hhmm.emission_log_likelihood(frames)
    assert together.shape == (6, hhmm.n_states_)
    np.testing.assert_allclose(together, single, rtol=1e-13, atol=1e-12)
    # One frame is the single call exactly.
    np.testing.assert_array_equal(hhmm.emission_log_likelihood(frames[:1]), single[:1])


def test_a_frame_the_joint_feature_step_refuses_fails_alone(model):
    # Three bodies begin together; body 2's frame has the wrong shape. Its frame fails with
    # the reason and the others get exactly the rows their own begin() gives.
    def bodies():
        synth = FingerSynthesizer(model, SynthesisConfig(max_bodies=6))
        return [synth._new_body(b) for b in (1, 2, 3)]

    frames = []
    for b in (1, 2, 3):
        frame = waving_frames(1, body_id=b, lateral=0.7 * b, seed=b)[0]
        frames.append(AssembledFrame(b, 10**9, frame, True, frozenset()))
    # SensorFrame itself refuses the shape: a look-alike carries it.
    broken = SimpleNamespace(time=frames[1].frame.time, positions=np.zeros((3, 3)),
                             tracking=np.zeros(3, np.int8))
    frames[1] = dataclasses.replace(frames[1], frame=broken)
    together = begin_bodies(list(zip(bodies(), frames)), 0)
    alone = [body.begin(frame, 0) for body, frame in zip(bodies(), frames)]
    for (started, notices), (expected, expected_notices) in zip(together, alone):
        assert notices == expected_notices and started.failure == expected.failure
        for row, expected_row in zip(started.rows, expected.rows):
            if expected_row is None:
                assert row is None
            else:
                np.testing.assert_array_equal(row, expected_row)
    assert 'positions' in together[1][0].failure and together[0][0].failure == ''


def test_each_result_is_delivered_before_the_next_body_runs(model):
    synth = FingerSynthesizer(model, SynthesisConfig(max_bodies=6))
    ids = (1, 2, 3)
    bodies = {b: waving_frames(6, body_id=b, lateral=0.7 * b, seed=b) for b in ids}
    previous = dict.fromkeys(ids)
    for k in range(6):
        seen = []

        def deliver(result):
            # The left hands' last published poses when this result comes out.
            seen.append((result.body_id, {b: synth.bodies[b].hands['left'].shaper.output
                                          for b in ids if b in synth.bodies}))

        transforms = sum((message(frames[k], stamp_of(frames[k]))
                          for frames in bodies.values()), [])
        step = synth.process(transforms, (k + 1) * PERIOD_NS, deliver=deliver)
        assert [r.body_id for r in step.results] == [b for b, _ in seen] == list(ids)
        now = {r.body_id: r.hands['left'].fingers for r in step.results}
        for body_id, outputs in seen:
            for b in ids:
                # The bodies up to this one have run this frame, the ones after it not yet.
                expected = now[b] if b <= body_id else previous[b]
                if expected is None:
                    assert outputs[b] is None
                else:
                    np.testing.assert_array_equal(outputs[b], expected)
        if k >= 3:  # the poses move (the first frames are alike): the checks above can fail
            assert all(not np.array_equal(now[b], previous[b]) for b in ids)
        previous = now
