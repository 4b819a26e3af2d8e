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
Two reference implementations of the online forward filter, for the benchmark.

Both run the same recursion as :class:`finger_synth.learn.estimator.FingerEstimator` on
the same flattened model (:class:`FlatHMM`): predict with the sparse transition matrix,
weight by each state's Gaussian likelihood of the hand features h_t (the hand marginal of
the joint Gaussian), normalise, then output equation 9 (alpha-weighted conditional means
of the fingers within the likeliest phase).

* :class:`LiteralForwardFilter`: what the paper's appendix A reads like, written as it
  reads: a Python loop over states, each summing its predecessors and evaluating its own
  Gaussian. Its cost shows what the vectorised banded filter saves.
* :class:`HmmlearnForwardFilter`: a user's obvious alternative, hmmlearn's
  ``GaussianHMM`` with the same states, means, covariances, start and (dense) transition
  matrix. hmmlearn has no online API, so each frame re-seeds ``startprob_`` with the
  predicted distribution (previous posterior times ``transmat_``) and scores the one new
  frame with ``score_samples``; that is exactly one forward step, timed per frame like the
  other filters.
"""

from dataclasses import dataclass
import math
import warnings

import numpy as np

N_PHASES = 5


@dataclass
class FlatHMM:
    """
    A hierarchical HMM flattened to one state space of S frame-states.

    :ivar n_hand: number of hand features (the first ``n_hand`` of D joint dimensions).
    :ivar startprob: (S,) initial state distribution.
    :ivar trans_from: (E,) int, source state of each non-zero transition.
    :ivar trans_to: (E,) int, target state of each non-zero transition.
    :ivar trans_prob: (E,) probability of each transition; rows sum to 1.
    :ivar means: (S, D) joint means [h, f].
    :ivar covariances: (S, D, D) joint covariances.
    :ivar state_phase: (S,) int phase 0..4 of each state.

    """

    n_hand: int
    startprob: np.ndarray
    trans_from: np.ndarray
    trans_to: np.ndarray
    trans_prob: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    state_phase: np.ndarray

    @property
    def n_states(self):
        """Return S, the number of frame-states."""
        return len(self.startprob)

    def dense_transitions(self):
        """Return the (S, S) dense transition matrix (memory S^2 * 8 bytes)."""
        matrix = np.zeros((self.n_states, self.n_states))
        np.add.at(matrix, (self.trans_from, self.trans_to), self.trans_prob)
        return matrix

    def conditional(self):
        """
        Return the per-state terms of equations 5 to 7.

        :return: (hand means (S, n_h), hand precisions (S, n_h, n_h), log-dets (S,),
            finger means (S, n_f), regression gains (S, n_f, n_h)).
        """
        n_h = self.n_hand
        s_hh = self.covariances[:, :n_h, :n_h]
        s_fh = self.covariances[:, n_h:, :n_h]
        precision = np.linalg.inv(s_hh)
        _, logdet = np.linalg.slogdet(s_hh)
        gain = s_fh @ precision
        return self.means[:, :n_h], precision, logdet, self.means[:, n_h:], gain


class LiteralForwardFilter:
    """Forward filter written as a plain per-state loop (reference for speed and values)."""

    def __init__(self, flat):
        """Precompute predecessor lists and per-state Gaussian terms from ``flat``."""
        self.flat = flat
        mean_h, precision, logdet, mean_f, gain = flat.conditional()
        self._mean_h = list(mean_h)
        self._precision = list(precision)
        self._log_norm = [-0.5 * (ld + flat.n_hand * math.log(2 * math.pi)) for ld in logdet]
        self._mean_f = list(mean_f)
        self._gain = list(gain)
        self._phase = [int(p) for p in flat.state_phase]
        self._predecessors = [[] for _ in range(flat.n_states)]
        for i, j, p in zip(flat.trans_from, flat.trans_to, flat.trans_prob):
            self._predecessors[int(j)].append((int(i), float(p)))
        self.reset()

    def reset(self):
        """Forget the input so far."""
        self.alpha = None

    def filter(self, h):  # noqa: A003 (the estimator API name)
        """Advance one frame with hand features h (n_hand,); return (fingers, phase posterior)."""
        n = self.flat.n_states
        log_like = [0.0] * n
        for j in range(n):
            d = h - self._mean_h[j]
            log_like[j] = self._log_norm[j] - 0.5 * float(d @ self._precision[j] @ d)
        peak = max(log_like)
        alpha = [0.0] * n
        for j in range(n):
            if self.alpha is None:
                prior = float(self.flat.startprob[j])
            else:
                prior = 0.0
                for i, p in self._predecessors[j]:
                    prior += self.alpha[i] * p
            alpha[j] = prior * math.exp(log_like[j] - peak)
        total = sum(alpha)
        if total <= 0.0:
            alpha = [float(p) for p in self.flat.startprob]
            total = 1.0
        phase_posterior = [0.0] * N_PHASES
        for j in range(n):
            alpha[j] /= total
            phase_posterior[self._phase[j]] += alpha[j]
        self.alpha = alpha
        best = max(range(N_PHASES), key=lambda k: phase_posterior[k])
        fingers = np.zeros(len(self._mean_f[0]))
        for j in range(n):
            if self._phase[j] == best and alpha[j] > 0.0:
                fingers += alpha[j] * (self._mean_f[j] + self._gain[j] @ (h - self._mean_h[j]))
        return fingers / phase_posterior[best], np.array(phase_posterior)


class HmmlearnForwardFilter:
    """One online forward step per frame with hmmlearn's GaussianHMM (dense transitions)."""

    def __init__(self, flat):
        """Build a full-covariance GaussianHMM over the hand features of ``flat``."""
        from hmmlearn.hmm import GaussianHMM
        self.flat = flat
        n_h = flat.n_hand
        model = GaussianHMM(n_components=flat.n_states, covariance_type='full',
                            init_params='', params='', implementation='log')
        model.n_features = n_h
        model.startprob_ = np.asarray(flat.startprob, dtype=float)
        model.transmat_ = flat.dense_transitions()
        model.means_ = flat.means[:, :n_h]
        model.covars_ = flat.covariances[:, :n_h, :n_h]
        self.model = model
        _, _, _, self._mean_f, self._gain = flat.conditional()
        self._mean_h = flat.means[:, :n_h]
        self._phase = np.asarray(flat.state_phase)
        self.reset()

    def reset(self):
        """Forget the input so far."""
        self.model.startprob_ = np.asarray(self.flat.startprob, dtype=float)
        self.posterior = None

    def filter(self, h):  # noqa: A003 (the estimator API name)
        """Advance one frame with hand features h (n_hand,); return (fingers, phase posterior)."""
        if self.posterior is not None:
            predicted = self.posterior @ self.model.transmat_
            self.model.startprob_ = predicted / predicted.sum()
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            _, posterior = self.model.score_samples(np.asarray(h, dtype=float)[None, :])
        self.posterior = posterior[0]
        phase_posterior = np.bincount(self._phase, weights=self.posterior,
                                      minlength=N_PHASES)
        best = int(np.argmax(phase_posterior))
        inside = self._phase == best
        weights = self.posterior[inside]
        conditional = self._mean_f[inside] + np.einsum(
            'sfh,sh->sf', self._gain[inside], h - self._mean_h[inside])
        fingers = weights @ conditional / max(weights.sum(), 1e-300)
        return fingers, phase_posterior
