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

"""Scoring functions on hand-made inputs whose figures are known."""

from finger_synth.evaluation import motion_scoring, scoring
import numpy as np
import pytest


def test_gestures_are_runs_of_equal_labels():
    labels = ['', 'ok', 'ok', '', '', 'wipe', 'wipe', 'wipe', 'ok']
    gestures = scoring.gestures_from_frame_labels('t', labels)
    assert [(g.label, g.start, g.end) for g in gestures] == [
        ('ok', 1, 3), ('wipe', 5, 8), ('ok', 8, 9)]


def test_decision_is_most_weight_with_abstentions_and_first_class_on_ties():
    classes = ['a', 'b', 'c']
    one_hot = scoring.label_weights(['', 'b', 'b', 'a', ''], classes)
    assert one_hot.shape == (5, 3) and one_hot.sum() == 3
    assert scoring.decide_class(one_hot, classes) == 'b'
    assert scoring.decide_class(scoring.label_weights(['b', 'a'], classes), classes) == 'a'
    assert scoring.decide_class(scoring.label_weights(['', 'zzz'], classes), classes) == ''
    # Weight, not frame count: two frames leaning 'a' lose to one frame sure of 'c'.
    weights = [[0.4, 0.3, 0.3], [0.4, 0.3, 0.3], [0.0, 0.0, 1.0]]
    assert scoring.decide_class(weights, classes) == 'c'


def test_engagement_is_distance_times_the_gestures_mean_speed():
    gestures = [scoring.Gesture('t', 'a', 2, 5), scoring.Gesture('t', 'b', 6, 8)]
    frame_index = np.array([0, 1, 2, 3, 4, 6, 7, 8])  # source frame 5 was dropped
    distance = np.array([9.0, 9.0, 0.5, 1.0, np.nan, 0.2, 0.4, 9.0])
    speed = np.array([9.0, 9.0, 1.0, 2.0, 3.0, np.nan, 1.0, 9.0])
    scale = scoring.hand_engagement(distance, speed, frame_index, gestures)
    # Gesture a: mean speed 2; gesture b: (0 + 1) / 2 (a lost frame counts 0); outside: 0.
    np.testing.assert_allclose(scale, [0.0, 0.0, 1.0, 2.0, 0.0, 0.1, 0.2, 0.0])
    with pytest.raises(ValueError, match='must all be'):
        scoring.hand_engagement(distance[:3], speed, frame_index, gestures)


def test_an_idle_hand_is_outvoted_by_the_engaged_one():
    classes = ['a', 'b']
    gestures = [scoring.Gesture('t', 'a', 0, 4)]
    frames = np.arange(4)
    # The gesturing hand votes 'a' from far out and moving; the idle hand votes 'b' on every
    # frame, more often than not, but from near rest and hardly moving.
    active = scoring.hand_engagement(np.full(4, 0.6), np.full(4, 1.0), frames, gestures)
    idle = scoring.hand_engagement(np.full(4, 0.05), np.full(4, 0.1), frames, gestures)
    votes_active = scoring.label_weights(['a', 'a', 'b', ''], classes)
    votes_idle = scoring.label_weights(['b', 'b', 'b', 'b'], classes)
    assert scoring.decide_class(votes_active + votes_idle, classes) == 'b'
    weighted = active[:, None] * votes_active + idle[:, None] * votes_idle
    assert scoring.decide_class(weighted, classes) == 'a'


def test_confusion_rows_are_rates_and_unassigned_counted_apart():
    classes = ['a', 'b']
    rates, unassigned, counts = scoring.confusion_matrix(
        ['a', 'a', 'a', 'a', 'b', 'b'], ['a', 'a', 'b', '', 'b', 'b'], classes)
    np.testing.assert_allclose(rates, [[0.5, 0.25], [0.0, 1.0]])
    np.testing.assert_allclose(unassigned, [0.25, 0.0])
    assert counts.tolist() == [4, 2]
    assert scoring.estimation_rate(['a', 'a', 'b'], ['a', '', 'a']) == pytest.approx(1 / 3)
    with pytest.raises(ValueError, match='not one of'):
        scoring.confusion_matrix(['x'], ['a'], classes)


def test_error_in_degrees_matches_a_known_offset():
    truth = np.zeros((10, 20))
    estimated = np.full((10, 20), np.radians(3.0))
    estimated[9] = np.radians(13.0)
    errors = scoring.per_frame_error_deg(estimated, truth)
    np.testing.assert_allclose(errors[:9], 3.0)
    rmse, p95 = scoring.error_summary_deg(errors)
    assert rmse == pytest.approx(np.sqrt((9 * 9 + 169) / 10))
    assert 3.0 < p95 <= 13.0
    with pytest.raises(ValueError, match='must both be'):
        scoring.per_frame_error_deg(np.zeros((3, 2)), np.zeros((3, 3)))


def test_jerk_ratio_sees_jitter_and_ignores_gaps():
    rng = np.random.default_rng(0)
    dt = 1 / 30
    t = np.arange(120) * dt
    truth = np.sin(2 * np.pi * 0.5 * t)[:, None] * np.ones((1, 20))
    frames = np.arange(120)
    assert scoring.jerk_ratio(truth, truth, frames, dt) == pytest.approx(1.0)
    noisy = truth + rng.normal(0, 0.01, truth.shape)
    assert scoring.jerk_ratio(noisy, truth, frames, dt) > 10
    smooth = 0.5 * truth
    assert scoring.jerk_ratio(smooth, truth, frames, dt) == pytest.approx(0.25)
    # A jump across a dropped frame is not jerk: drop frames 50..59 and shift the output.
    keep = (frames < 50) | (frames >= 60)
    shifted = truth.copy()
    shifted[60:] += 1.0
    ratio = scoring.jerk_ratio(shifted[keep], truth[keep], frames[keep], dt)
    assert ratio == pytest.approx(1.0)


def test_method_score_accumulates_takes():
    classes = ['a', 'b']
    score = scoring.MethodScore(classes, 1 / 30)
    truth = np.zeros((6, 20))
    gestures = [scoring.Gesture('t', 'a', 0, 3), scoring.Gesture('t', 'b', 3, 6)]
    weights = scoring.label_weights(['a', 'a', 'b', 'a', 'a', ''], classes)
    row = score.add_take('t', truth + np.radians(2.0), truth, np.arange(6), weights, gestures)
    assert row['correct'] == 1 and row['gestures'] == 2
    summary = score.summary()
    assert summary['estimation_rate'] == pytest.approx(0.5)
    assert summary['confusion'] == [[1.0, 0.0], [1.0, 0.0]]
    assert summary['finger_rmse_deg'] == pytest.approx(2.0)
    assert score.summary(with_classes=False)['estimation_rate'] is None
    with pytest.raises(ValueError, match='class_weights'):
        score.add_take('t', truth, truth, np.arange(6), weights[:, :1], gestures)


def _waves(n_frames=300, n_joints=4, seed=0):
    """Smooth random finger curves (T, J) radians with about 0.2 rad of motion, seeded."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) / 30.0
    periods = rng.uniform(1.0, 3.0, n_joints)
    phases = rng.uniform(0, 2 * np.pi, n_joints)
    return 0.4 + 0.2 * np.sin(2 * np.pi * t[:, None] / periods + phases)


def test_motion_figures_of_a_delayed_damped_copy():
    truth = _waves()
    truth[:, 3] = 0.3  # a joint the capture holds still: left out
    late = np.roll(truth, 4, axis=0)  # the output follows 4 frames late
    late[:4] = truth[0]
    figures = motion_scoring.motion_figures(0.5 * late + 0.1, truth)
    assert figures['moving_joints'] == 3
    assert figures['lag_frames'] == 4
    assert figures['motion_ratio'] == pytest.approx(0.5, rel=0.03)
    assert 0.5 < figures['finger_corr'] < 0.99
    exact = motion_scoring.motion_figures(truth, truth)
    assert exact['finger_corr'] == pytest.approx(1.0) and exact['lag_frames'] == 0
    assert exact['motion_ratio'] == pytest.approx(1.0)
    assert motion_scoring.best_lag(truth[3:, 0], truth[:-3, 0]) == -3  # output early
    # A constant output: no correlation, no motion, no lag to measure.
    still = motion_scoring.motion_figures(np.tile(truth.mean(axis=0), (len(truth), 1)), truth)
    assert still['finger_corr'] == 0.0 and still['motion_ratio'] == 0.0
    assert still['lag_frames'] is None
    assert motion_scoring.motion_figures(truth[:, 3:], truth[:, 3:])['finger_corr'] is None


def test_rows_carry_the_motion_figures_and_the_ratio_to_the_reference():
    truth = _waves(seed=1)
    reference = np.tile(truth.mean(axis=0), (len(truth), 1))
    score = scoring.MethodScore([], 1 / 30)
    frames = np.arange(len(truth))
    score.add_take('a@1/2', truth + 0.5 * (reference - truth), truth, frames,
                   np.zeros((len(truth), 0)), [], reference, source='a')
    score.add_take('a@2/2', reference, truth, frames, np.zeros((len(truth), 0)), [], reference,
                   source='a')
    rows = score.per_take
    assert rows[0]['source'] == 'a' and rows[0]['finger_rmse_ratio'] == pytest.approx(0.5)
    assert rows[1]['finger_rmse_ratio'] == pytest.approx(1.0)
    summary = score.summary(with_classes=False)
    assert summary['finger_rmse_ratio'] == pytest.approx(np.sqrt((0.25 + 1.0) / 2))
    assert summary['motion_ratio'] == pytest.approx(0.25)
    assert summary['finger_corr'] == pytest.approx(0.5)
    assert summary['lag_frames'] == 0.0
