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

"""The likeliest phase or sub-model: ties that only rounding breaks go to the first."""

from finger_synth.learn.decision_ties import first_maximum
import numpy as np


def test_a_tie_within_rounding_goes_to_the_first_and_a_real_lead_wins():
    # The phase posterior of a hand after a restart (start distribution: phases 0 and 3 carry
    # the same mass), as two summation orders leave it: numpy 1.23 gave the filter the second.
    tied = np.array([0.34738507, 0.0, 0.30522985, 0.34738507, 0.0])
    nudged = tied + np.array([-5.55e-17, 0.0, 1.1e-16, 0.0, 0.0])
    assert int(np.argmax(nudged)) == 3  # what a plain argmax does with it
    assert first_maximum(tied) == 0 and first_maximum(nudged) == 0
    assert first_maximum(tied + [0.0, 0.0, 0.0, 1e-6, 0.0]) == 3
    rows = np.array([nudged, [0.1, 0.5, 0.2, 0.1, 0.1]])
    np.testing.assert_array_equal(first_maximum(rows), [0, 1])


def test_log_scores_and_candidates_left_out():
    assert first_maximum([-np.inf, -3.0, -3.0 * (1 + 1e-13), -2.0]) == 3
    assert first_maximum([-np.inf, -3.0 * (1 + 1e-13), -3.0, -np.inf]) == 1
    with np.errstate(invalid='ignore'):
        np.testing.assert_array_equal(
            first_maximum([[-np.inf, -np.inf], [1.0, np.inf], [-1.0, -1.0 - 1e-13]]), [0, 1, 0])


def test_a_nan_wins_alike_in_one_row_and_in_rows():
    row = np.array([0.2, 0.5, np.nan, 0.3, np.nan])
    assert first_maximum(row) == int(np.argmax(row)) == 2
    with np.errstate(invalid='ignore'):
        np.testing.assert_array_equal(first_maximum(np.array([row, [0.1, 0.4, 0.4, 0, 0]])),
                                      [2, 1])
