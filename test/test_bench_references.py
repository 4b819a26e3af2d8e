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

"""The two reference filters agree with a dense numpy forward recursion."""

from finger_synth.evaluation.reference_filters import FlatHMM
from finger_synth.evaluation.reference_filters import HmmlearnForwardFilter
from finger_synth.evaluation.reference_filters import LiteralForwardFilter
import numpy as np
from scipy.stats import multivariate_normal


def _random_flat(rng, lengths, n_hand=3, n_finger=2):
    """Left-to-right chains, one per phase in turn, last states exit to every first state."""
    starts = np.cumsum([0] + lengths[:-1])
    n = sum(lengths)
    dim = n_hand + n_finger
    rows, cols, probs = [], [], []
    firsts = list(starts)
    for start, length in zip(starts, lengths):
        for j in range(start, start + length - 1):
            rows += [j, j]
            cols += [j, j + 1]
            probs += [0.5, 0.5]
        last = start + length - 1
        rows.append(last)
        cols.append(last)
        probs.append(0.5)
        for first in firsts:
            rows.append(last)
            cols.append(first)
            probs.append(0.5 / len(firsts))
    a = rng.normal(size=(n, dim, dim))
    covariances = a @ a.transpose(0, 2, 1) + dim * np.eye(dim)
    phase = np.repeat(np.arange(len(lengths)) % 5, lengths)
    startprob = np.zeros(n)
    startprob[firsts] = 1 / len(firsts)
    means = rng.normal(size=(n, dim))
    flat = FlatHMM.from_joint(n_hand, startprob, np.array(rows), np.array(cols),
                              np.array(probs), means, covariances, phase)
    return flat, means, covariances


def _dense_reference(flat, means, covariances, stream):
    """Textbook filter: alpha_t = normalise((alpha_{t-1} A) * b(h_t)), then equation 9."""
    matrix = flat.dense_transitions()
    n_h = flat.n_hand
    alpha = None
    outputs = []
    for h in stream:
        like = np.array([multivariate_normal(means[j, :n_h], covariances[j, :n_h, :n_h]).pdf(h)
                         for j in range(flat.n_states)])
        prior = flat.startprob if alpha is None else alpha @ matrix
        alpha = prior * like
        alpha /= alpha.sum()
        phase_post = np.bincount(flat.state_phase, alpha, minlength=5)
        best = np.argmax(phase_post)
        out = np.zeros(means.shape[1] - n_h)
        for j in np.flatnonzero(flat.state_phase == best):
            cov = covariances[j]
            gain = cov[n_h:, :n_h] @ np.linalg.inv(cov[:n_h, :n_h])
            out += alpha[j] * (means[j, n_h:] + gain @ (h - means[j, :n_h]))
        outputs.append((out / phase_post[best], phase_post))
    return outputs


def test_literal_and_hmmlearn_match_the_dense_recursion():
    rng = np.random.default_rng(5)
    flat, means, covariances = _random_flat(rng, [3, 4, 2, 5, 3, 4])
    assert np.allclose(flat.dense_transitions().sum(axis=1), 1.0)
    stream = rng.normal(size=(25, 3))
    expected = _dense_reference(flat, means, covariances, stream)
    for filt in (LiteralForwardFilter(flat), HmmlearnForwardFilter(flat)):
        for h, (fingers, phase_post) in zip(stream, expected):
            got_fingers, got_phase = filt.filter(h)
            np.testing.assert_allclose(got_phase, phase_post, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(got_fingers, fingers, rtol=1e-9, atol=1e-12)
        filt.reset()
        again, _ = filt.filter(stream[0])
        np.testing.assert_allclose(again, expected[0][0], rtol=1e-9)
