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

"""Baselines on hand-made data where the right answer is known."""

from finger_synth.evaluation import baselines
from finger_synth.evaluation import scoring
import numpy as np
import pytest
from scipy.spatial.transform import Rotation


def _smooth_map_data(rng, n):
    """Fingers a smooth function of 3 hand features; class by the sign of h0."""
    hand = rng.uniform(-1, 1, (n, 3))
    fingers = np.stack([np.sin(hand[:, 0] * (1 + 0.1 * k)) + hand[:, 1] * 0.1 * k
                        for k in range(20)], axis=1)
    labels = np.where(hand[:, 0] > 0, 'up', 'down').astype(object)
    return hand, fingers, labels


def test_nearest_neighbour_beats_mean_pose_on_a_smooth_map():
    rng = np.random.default_rng(1)
    hand, fingers, labels = _smooth_map_data(rng, 2000)
    test_hand, test_fingers, test_labels = _smooth_map_data(rng, 300)
    knn = baselines.NearestNeighbourBaseline(n_neighbors=5).fit(hand, fingers, labels)
    mean = baselines.MeanPoseBaseline().fit(fingers)
    knn_out, knn_labels = knn.predict(test_hand)
    mean_out, mean_labels = mean.predict(len(test_hand))
    knn_rmse, _ = scoring.error_summary_deg(scoring.per_frame_error_deg(knn_out, test_fingers))
    mean_rmse, _ = scoring.error_summary_deg(
        scoring.per_frame_error_deg(mean_out, test_fingers))
    assert knn_rmse < 0.3 * mean_rmse
    assert np.mean(knn_labels == test_labels) > 0.95
    assert set(mean_labels) == {''}


def test_nearest_neighbour_holds_output_on_nan_rows():
    rng = np.random.default_rng(2)
    hand, fingers, labels = _smooth_map_data(rng, 200)
    knn = baselines.NearestNeighbourBaseline(n_neighbors=3).fit(hand, fingers, labels)
    query = hand[:5].copy()
    query[2] = np.nan
    out, out_labels = knn.predict(query)
    np.testing.assert_array_equal(out[2], out[1])
    assert out_labels[2] == ''
    with pytest.raises(ValueError, match='share their first axis'):
        knn.fit(hand, fingers[:-1], labels)


def _segment(rng, kind, n):
    t = np.linspace(0, 1, n)[:, None]
    arm = np.concatenate([np.sin(np.pi * t * (kind + 1)) * np.ones((1, 3)),
                          np.cos(np.pi * t * (kind + 2)) * np.ones((1, 6))], axis=1)
    arm = arm + rng.normal(0, 0.02, arm.shape)
    fingers = np.full((n, 20), 0.3 * kind) + 0.1 * t
    return baselines.MotionSegment(arm, fingers, 'class%d' % kind)


def test_segment_search_finds_the_matching_shape_and_warps_its_fingers():
    rng = np.random.default_rng(3)
    training = [_segment(rng, kind, n) for kind in range(4) for n in (20, 28)]
    search = baselines.SegmentSearchBaseline(n_candidates=2).fit(training)
    queries = [_segment(rng, kind, 24) for kind in (2, 0, 3)]
    fingers, labels, chosen = search.predict([q.arm for q in queries])
    assert len(fingers) == 72 and len(labels) == 72
    assert [training[i].label for i in chosen] == ['class2', 'class0', 'class3']
    np.testing.assert_allclose(fingers[:24, 0], 0.6, atol=0.11)
    assert fingers[23, 0] > fingers[0, 0]


def test_wrist_features_are_relative_to_the_root():
    rng = np.random.default_rng(4)
    n = 5
    positions = rng.normal(0, 1, (n, 25, 3))
    positions[:, 20] = positions[:, 0] + [0, 0.5, 0]
    orientations = np.full((n, 25, 4), np.nan)
    root = Rotation.from_rotvec(rng.normal(0, 1, (n, 3)))
    wrist_local = Rotation.from_rotvec([0.3, 0, 0])
    orientations[:, 0] = root.as_quat()
    orientations[:, 10] = (root * wrist_local).as_quat()
    features = baselines.wrist_arm_features(positions, orientations, 'right',
                                            orientation_weight=1.0)
    expected = root.inv().apply(positions[:, 10] - positions[:, 0]) / 0.5
    np.testing.assert_allclose(features[:, :3], expected, atol=1e-12)
    columns = wrist_local.as_matrix()[:, :2].T.reshape(6)
    np.testing.assert_allclose(features[:, 3:], np.tile(columns, (n, 1)), atol=1e-12)
    orientations[2, 10] = np.nan
    assert np.all(np.isnan(
        baselines.wrist_arm_features(positions, orientations, 'right')[2]))
