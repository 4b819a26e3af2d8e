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
Hand emissions of the HHMM's states: log-densities of the hand marginal, all states at once.

Precomputed from the fitted means and hand covariances: whitening factors, whitened means
about one common centre (precision under a large offset) and the constant terms, so that one
frame is one matrix-vector product over contiguous arrays.

Cost per frame when every state carries mass: ``'tied_phase'`` whitens h once per phase and
``'tied'`` once per sub-model, then each is one dot of H per state, using
``|W h - W mu_j|^2 = |W h|^2 - 2 (W mu_j).(W h) + |W mu_j|^2`` with the whitened means
precomputed: one (S, H) matrix-vector product per frame ('tied_phase': one per phase block
when the sub-models are sorted by phase, see ``HierarchicalHMM.sorted_by_phase``); ``'diag'``
is one (S, 2H) product; ``'full'`` expands the quadratic form the same way with each state's
precision ``P_j = W_j^T W_j``: ``x^T P_j x`` is the dot of P_j's upper triangle (off-diagonal
terms doubled) with the products ``x_a x_b``, so one frame is one (S, H (H + 1) / 2 + H)
matrix-vector product. That reads about half the bytes of whitening every state (S H^2), and
the product is memory-bound: the factors are megabytes that other work evicts between frames
(measured, default-corpus model, 895 states, 6 hands of one frame: 0.19 against 0.35 ms).
"""

from finger_synth.learn.gaussian import cholesky_whitening, LOG_2PI
from finger_synth.learn.model_schema import N_PHASES
import numpy as np


class HandEmissions:
    """The hand log-densities of S states, for one covariance type."""

    def __init__(self, means, hand_covariances, covariance_type, state_submodel, state_phase,
                 submodel_length, phase_bounds):
        """
        Precompute the emission factors.

        Parameters
        ----------
        means
            (S, D) joint means, hand block first.
        hand_covariances
            per ``covariance_type``: (S, H, H) full, (S, H) diag, (K, H, H) tied,
            (5, H, H) tied_phase.
        covariance_type
            'full', 'diag', 'tied' or 'tied_phase'.
        state_submodel
            (S,) sub-model of each state.
        state_phase
            (S,) phase of each state.
        submodel_length
            (K,) states per sub-model.
        phase_bounds
            (6,) state range of each phase, or None when the sub-models are not sorted by
            phase.

        """
        n_hand = hand_covariances.shape[-1]
        self.covariance_type = covariance_type
        self.state_submodel = state_submodel
        self.state_phase = state_phase
        self.submodel_length = submodel_length
        self.n_states = int(state_submodel.shape[0])
        self.n_submodels = int(submodel_length.shape[0])
        self.phase_sorted = phase_bounds is not None
        self.phase_bounds = phase_bounds
        self._equal_lengths = bool(np.all(submodel_length == submodel_length[0]))
        self._hand_means = np.ascontiguousarray(means[:, :n_hand])
        self._hand_centre = self._hand_means.mean(axis=0)
        ctype = covariance_type
        cov = hand_covariances
        if ctype == 'full':
            whitening, half_log_det = cholesky_whitening(cov)
            self._quadratic_form(whitening, self._hand_means - self._hand_centre,
                                 half_log_det)
            return
        if ctype == 'diag':
            self._inv_std = 1.0 / np.sqrt(cov)
            half_log_det = 0.5 * np.log(cov).sum(axis=1)
        else:
            self._whitening, half_log_det = cholesky_whitening(cov)
            self._whitening_rows = self._whitening.reshape(-1, n_hand)
            owner = state_submodel if ctype == 'tied' else state_phase
            # Means whitened about one centre: |W (h - c) - W (mu - c)|^2 keeps its
            # precision when the features carry a large common offset.
            self._white_means = np.einsum('sij,sj->si', self._whitening[owner],
                                          self._hand_means - self._hand_centre)
            half_log_det = half_log_det[owner]
        self._log_norm = np.ascontiguousarray(-half_log_det - 0.5 * n_hand * LOG_2PI)
        if ctype in ('tied', 'tied_phase'):
            # Expanded square |v - m_j|^2 = |v|^2 - 2 m_j.v + |m_j|^2: one matrix-vector
            # product over the contiguous (S, H) whitened means per frame, no S x H temporary.
            self._emission_const = self._log_norm - 0.5 * np.einsum(
                'sh,sh->s', self._white_means, self._white_means)
        elif ctype == 'diag':
            # -(h - mu)^2 / (2 var) summed = const + [(mu - c) / var, -1 / (2 var)] . [h - c,
            # (h - c)^2]: one (S, 2H) product per frame.
            precision = self._inv_std ** 2
            centred = self._hand_means - self._hand_centre
            self._diag_design = np.ascontiguousarray(
                np.concatenate([centred * precision, -0.5 * precision], axis=1))
            self._emission_const = self._log_norm - 0.5 * np.einsum(
                'sh,sh->s', centred * centred, precision)

    def _quadratic_form(self, whitening, centred_means, half_log_det):
        """
        Precompute the expanded full-covariance log-densities (see the module docstring).

        ``log N(h) = const_j + (P_j m_j).x - 0.5 sum_{a <= b} k_ab P_j,ab x_a x_b`` with
        ``x = h - c``, ``m_j = mu_j - c`` about the common centre c (so the terms stay near
        the size of the result) and ``k_ab`` 1 on the diagonal, 2 above it; ``whitening``
        (S, H, H) and ``half_log_det`` (S,) from :func:`cholesky_whitening`.
        """
        n_hand = whitening.shape[-1]
        precision = np.einsum('sji,sjk->sik', whitening, whitening)
        self._upper = np.triu_indices(n_hand)
        doubled = np.where(self._upper[0] == self._upper[1], 1.0, 2.0)
        linear = np.einsum('sij,sj->si', precision, centred_means)
        self._quadratic_design = np.ascontiguousarray(np.concatenate(
            [-0.5 * doubled * precision[:, self._upper[0], self._upper[1]], linear], axis=1))
        self._log_norm = np.ascontiguousarray(-half_log_det - 0.5 * n_hand * LOG_2PI)
        self._emission_const = self._log_norm - 0.5 * np.einsum(
            'sh,sh->s', centred_means, linear)

    def _quadratic_terms(self, centred):
        """[x_a x_b for a <= b, x]: (..., H (H + 1) / 2 + H) of (..., H) ``centred``."""
        rows, cols = self._upper
        return np.concatenate([centred[..., rows] * centred[..., cols], centred], axis=-1)

    def some_states(self, h, states):
        """
        Log-density of the hand marginal of each state at one hand frame.

        Parameters
        ----------
        h
            (H,) finite hand features, or (B, H): B frames (hands of several bodies).
        states
            int array of n state indices.

        Returns
        -------
        (n,) natural-log densities, or (B, n).

        """
        if h.ndim == 2:
            return self._some_states_batch(h, states)
        ctype = self.covariance_type
        # np.take gathers rows several times faster than fancy indexing.
        if ctype == 'diag':
            white = h - np.take(self._hand_means, states, axis=0)
            white *= np.take(self._inv_std, states, axis=0)
        elif ctype == 'full':
            return self._quadratic_design.take(states, axis=0) @ \
                self._quadratic_terms(h - self._hand_centre) + \
                self._emission_const.take(states)
        elif ctype == 'tied':
            owner = np.take(self.state_submodel, states)
            needed = np.zeros(self.n_submodels, dtype=bool)
            needed[owner] = True
            used = np.flatnonzero(needed)
            if 4 * used.size > self.n_submodels:
                # Most sub-models carry mass: one contiguous product beats gathering.
                projected = (self._whitening_rows @ (h - self._hand_centre)).reshape(
                    self.n_submodels, -1)
            else:
                projected = np.empty((self.n_submodels, h.shape[0]))
                projected[used] = np.take(self._whitening, used, axis=0) @ \
                    (h - self._hand_centre)
            white = np.take(projected, owner, axis=0)
            white -= np.take(self._white_means, states, axis=0)
        else:
            projected = self._whitening @ (h - self._hand_centre)
            white = np.take(projected, np.take(self.state_phase, states), axis=0)
            white -= np.take(self._white_means, states, axis=0)
        return np.take(self._log_norm, states) - 0.5 * np.einsum('ij,ij->i', white, white)

    def all_states(self, h):
        """
        Hand log-densities of all S states at once (see :meth:`some_states`).

        ``h`` (H,) gives (S,); (B, H), B frames (hands of several bodies), gives (B, S), for
        'full' as one (B, H (H + 1) / 2 + H) x (., S) product that reads the factors once for
        all B (they are megabytes, and the product is memory-bound); equal to B single calls to
        rounding (summation order), and a single (1, H) row is exactly the single call.

        Cost per frame: 'tied_phase' five H x H whitenings plus one (S, H) matrix-vector
        product (split per phase when the sub-models are sorted by phase); 'tied' K
        whitenings plus one dot of H per state; 'diag' one (S, 2H) product; 'full' one
        (S, H (H + 1) / 2 + H) product (the dearest, by a factor of about H / 2).
        """
        if h.ndim == 2:
            return self._all_states_batch(h)
        ctype = self.covariance_type
        centred = h - self._hand_centre
        if ctype == 'full':
            return self._quadratic_design @ self._quadratic_terms(centred) + \
                self._emission_const
        if ctype == 'diag':
            out = self._diag_design @ np.concatenate([centred, centred * centred])
        elif ctype == 'tied_phase':
            projected = self._whitening @ centred
            squared = np.einsum('ph,ph->p', projected, projected)
            if self.phase_sorted:
                out = np.empty(self.n_states)
                bounds = self.phase_bounds
                for phase in range(N_PHASES):
                    lo, hi = int(bounds[phase]), int(bounds[phase + 1])
                    if hi > lo:
                        np.dot(self._white_means[lo:hi], projected[phase], out=out[lo:hi])
                        out[lo:hi] -= 0.5 * squared[phase]
            else:
                scores = self._white_means @ projected.T
                out = np.take_along_axis(scores, self.state_phase[:, None], axis=1)[:, 0]
                out -= 0.5 * np.take(squared, self.state_phase)
        else:
            n_sub = self.n_submodels
            projected = (self._whitening_rows @ centred).reshape(n_sub, -1)
            squared = np.einsum('kh,kh->k', projected, projected)
            if self._equal_lengths:
                length = int(self.submodel_length[0])
                out = np.einsum('klh,kh->kl', self._white_means.reshape(n_sub, length, -1),
                                projected).reshape(-1)
                out -= 0.5 * np.repeat(squared, length)
            else:
                out = np.einsum('sh,sh->s', self._white_means,
                                np.take(projected, self.state_submodel, axis=0))
                out -= 0.5 * np.take(squared, self.state_submodel)
        out += self._emission_const
        return out

    def _some_states_batch(self, frames, states):
        """(B, n) log-densities of (B, H) ``frames`` at n ``states``, see :meth:`some_states`."""
        if self.covariance_type != 'full':
            return np.array([self.some_states(h, states) for h in frames]).reshape(
                frames.shape[0], -1)
        # The gathered rows of the design are read once for all B frames.
        terms = self._quadratic_terms(frames - self._hand_centre)
        return terms @ self._quadratic_design.take(states, axis=0).T + \
            self._emission_const.take(states)

    def _all_states_batch(self, frames):
        """(B, S) log-densities of (B, H) ``frames``, see :meth:`all_states`."""
        n_frames = frames.shape[0]
        if self.covariance_type != 'full' or n_frames == 1:
            # The other types' products are H times cheaper: row by row is near the batch.
            return np.array([self.all_states(h) for h in frames]).reshape(n_frames, -1)
        # (B, H (H + 1) / 2 + H) x (., S): the design is read once for all B frames.
        terms = self._quadratic_terms(frames - self._hand_centre)
        return terms @ self._quadratic_design.T + self._emission_const
