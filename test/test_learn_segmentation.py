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

"""Phase segmentation on hand-made signals whose phases are known."""

from finger_synth.learn.segmentation import Phase, phase_counts, segment
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

FPS = 30.0


def minimum_jerk(n):
    s = np.linspace(0.0, 1.0, n)
    return 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5


def gesture_signal(rest=30, move=30, hold=30, amplitude=0.8):
    """Reach out along a line, hold, come back: d and v with the true phase boundaries."""
    x = np.concatenate([np.zeros(rest), amplitude * minimum_jerk(move),
                        np.full(hold, amplitude), amplitude * (1 - minimum_jerk(move)),
                        np.zeros(rest)])
    v = np.abs(np.gradient(x) * FPS)
    out_start = rest
    peak_out = rest + move // 2
    hold_start = rest + move
    back_start = hold_start + hold
    peak_back = back_start + move // 2
    rest_start = back_start + move
    truth = [(0, Phase.P3), (out_start, Phase.P1), (peak_out, Phase.P2),
             (hold_start, Phase.P3), (back_start, Phase.P4), (peak_back, Phase.P5),
             (rest_start, Phase.P3)]
    return x, v, truth


def test_a_gesture_splits_into_the_five_phases_at_the_right_frames():
    d, v, truth = gesture_signal()
    segments = segment(d, v, static_threshold=0.1, min_length=4)
    assert [s.phase for s in segments] == [phase for _, phase in truth]
    for seg, (start, _) in zip(segments, truth):
        # The static threshold eats the slow first and last frames of each move; the speed
        # peaks are exact.
        assert abs(seg.start - start) <= 4, (seg, start)
    peak_out, peak_back = truth[2][0], truth[5][0]
    assert segments[2].start in (peak_out - 1, peak_out)
    assert segments[5].start in (peak_back - 1, peak_back)
    np.testing.assert_array_equal(phase_counts(segments), [1, 1, 3, 1, 1])


def test_segments_tile_the_take():
    d, v, _ = gesture_signal()
    segments = segment(d, v)
    assert segments[0].start == 0 and segments[-1].end == len(d)
    for a, b in zip(segments, segments[1:]):
        assert a.end == b.start
        assert a.phase != b.phase
    assert sum(len(s) for s in segments) == len(d)


def test_a_higher_static_threshold_lengthens_the_holds():
    d, v, _ = gesture_signal()
    low = segment(d, v, static_threshold=0.05)
    high = segment(d, v, static_threshold=0.5)
    hold_low = sum(len(s) for s in low if s.phase == Phase.P3)
    hold_high = sum(len(s) for s in high if s.phase == Phase.P3)
    assert hold_high > hold_low + 10


def test_short_blips_are_merged_and_min_length_holds():
    d, v, _ = gesture_signal()
    rng = np.random.default_rng(0)
    v_noisy = v + 0.02 * rng.standard_normal(len(v)) ** 2
    d_noisy = d + 0.002 * rng.standard_normal(len(d))
    for min_length in (3, 6, 10):
        segments = segment(d_noisy, v_noisy, static_threshold=0.1, min_length=min_length)
        assert all(len(s) >= min_length for s in segments)
        assert [s.phase for s in segments] == [Phase.P3, Phase.P1, Phase.P2, Phase.P3,
                                               Phase.P4, Phase.P5, Phase.P3]


def test_a_reach_without_return_is_p1_then_p2_and_a_still_take_is_one_hold():
    x = np.concatenate([0.5 * minimum_jerk(40), np.full(20, 0.5)])
    v = np.abs(np.gradient(x) * FPS)
    phases = [s.phase for s in segment(x, v, static_threshold=0.05)]
    # The first slow frames are too few to be a hold: the take starts moving.
    assert phases == [Phase.P1, Phase.P2, Phase.P3]
    still = segment(np.zeros(50), np.zeros(50))
    assert len(still) == 1 and still[0].phase == Phase.P3 and len(still[0]) == 50
    assert segment(np.zeros(0), np.zeros(0)) == []


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match='one length'):
        segment(np.zeros(5), np.zeros(6))
    with pytest.raises(ValueError, match='finite'):
        segment(np.array([0.0, np.nan]), np.zeros(2))
    with pytest.raises(ValueError, match='min_length'):
        segment(np.zeros(5), np.zeros(5), min_length=0)
    with pytest.raises(ValueError, match='static_threshold'):
        segment(np.zeros(5), np.zeros(5), static_threshold=-1)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.integers(min_value=1, max_value=200), st.integers(min_value=1, max_value=8),
       st.integers(min_value=0, max_value=2 ** 31))
def test_any_signal_gives_a_tiling_of_long_enough_segments(n, min_length, seed):
    rng = np.random.default_rng(seed)
    d = np.cumsum(rng.normal(0, 0.05, n))
    v = np.abs(rng.normal(0, 0.3, n))
    segments = segment(d, v, static_threshold=0.1, min_length=min_length)
    assert segments[0].start == 0 and segments[-1].end == n
    assert all(a.end == b.start for a, b in zip(segments, segments[1:]))
    if n >= min_length:
        assert all(len(s) >= min_length for s in segments)
