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
Online finger estimation: the scaled forward recursion of a HierarchicalHMM (paper 5, A).

Per frame: predict through the banded transitions, weight by the hand-marginal emissions,
normalise (so the instant log-likelihood ``log p(h_t | h_1..t-1)`` is the log of the
normaliser and an hour of input never under- or overflows), then read out the phase posterior
(sum of alphas per phase), the likeliest phase, the likeliest sub-model within it, the progress
within that sub-model and the finger output:

* ``output='likeliest'``: paper eq. 9, alpha-weighted conditional means over the states of the
  likeliest phase;
* ``output='submodel'``: the same over the states of the likeliest sub-model only;
* ``output='mixture'``: over all states.

Each state's finger mean is read as the paper's conditional mean (eq. 6, ``regression=True``),
as its plain finger mean (``False``), or moved by one regression gain shared by all states
(``'pooled'``, :func:`pooled_regression`).

Pruning (documented thresholds): a state whose predicted probability is below
``prune_threshold`` is skipped for the emission and set to zero (beam search; exact with 0);
a state whose posterior is below ``output_threshold`` is left out of the finger output, which
is renormalised over the rest (exact with 0). The mass left out of the output is at most
``output_threshold`` times the number of states below it. The default prune threshold is tiny
(1e-100): 1e-20 doubled the finger error on held-out takes, 1e-50 and below were exact and
still skipped half the states. All-zero emissions (absurd input) count as a missing frame.

Cost: the recursion runs on the model with its sub-models sorted by phase
(:meth:`HierarchicalHMM.sorted_by_phase`; trained models are sorted already, others are copied
once), so every phase's states are one contiguous block. When more than a quarter of the
states carry mass, the emissions, normalisation and posteriors are computed over all states'
contiguous arrays (pruned states masked) and eq. 9 is one product over the chosen block:
``sum_j w_j (c_j + G_j h) = w @ c_block + (w @ G_block) h`` (per-sub-model gains: the weights
summed per sub-model first); with few active states the rows are gathered (same numbers).

Missing input: a frame with any NaN/inf feature makes a predict-only step; the finger output is
held and flagged ``valid=False``. After more than ``max_gap`` consecutive missing frames the
next valid frame restarts from the initial distribution.

Smoothing (the paper's future work) adds no latency: on a switch of the likeliest sub-model (or
the first valid frame after missing ones) the offset ``offset_0 = y_{t-1} - target_t`` between
the previous output and the new target is carried and decays as a critically damped spring,
``y_{t+k-1} = target_{t+k-1} + offset_0 (1 + k / tau) exp(-k / tau)`` for k = 1, 2, ... with
``tau = smoothing`` frames; the target itself is never delayed.

Follower (``follow_time`` > 0): the smoothed output then passes through a
:class:`~finger_synth.learn.readout.CriticalFollower`, a critically damped second-order
follower with velocity feed-forward. The output of a left-to-right chain read out by state
means is a staircase (one step per frame the posterior moves on, a larger one at every
switch). The follower bounds the jerk; with full feed-forward it adds no lag on a ramp.

Ridge read-out (``readout_blend`` > 0, a model trained with ``readout_ridge``): the output is
then mixed with a ridge regression of the fingers on h_t fitted under simulated sensor noise,
through its own follower (:class:`~finger_synth.learn.ridge_readout.RidgeBlend`); the
posterior, the decisions and the class weights are the HHMM's alone. ``readout_blend`` -1
takes the share training learned for the model (:mod:`~finger_synth.learn.readout_share`).
"""

import math

from finger_synth.learn.decision_ties import first_maximum
from finger_synth.learn.estimator_output import BatchOutput, EstimatorOutput
from finger_synth.learn.hhmm import N_PHASES
from finger_synth.learn.readout import CriticalFollower, pooled_regression, SwitchSmoother
from finger_synth.learn.ridge_readout import ridge_blend
import numpy as np

OUTPUT_MODES = ('likeliest', 'submodel', 'mixture')
REGRESSION_MODES = (False, True, 'pooled')
# Above this share of states carrying mass, the emissions and read-out run over all states'
# contiguous arrays (masking the rest) instead of gathering the active rows.
_DENSE_SHARE = 0.25


def _check_options(output, regression, smoothing, prune_threshold, output_threshold, max_gap,
                   likelihood_window, follow_time, follow_feedforward):
    """Raise ValueError naming the first option of FingerEstimator out of its range."""
    if output not in OUTPUT_MODES:
        raise ValueError(f'output must be one of {OUTPUT_MODES}, got {output!r}')
    if likelihood_window < 1:
        raise ValueError(f'likelihood_window must be >= 1, got {likelihood_window}')
    if (smoothing < 0 or prune_threshold < 0 or output_threshold < 0 or max_gap < 0
            or follow_time < 0):
        raise ValueError('smoothing, prune_threshold, output_threshold, max_gap, '
                         'and follow_time must be >= 0')
    if regression not in REGRESSION_MODES:
        raise ValueError(f'regression must be one of {REGRESSION_MODES}, got '
                         f'{regression!r}')
    if not 0.0 <= follow_feedforward <= 1.0:
        raise ValueError(f'follow_feedforward must be in [0, 1], got {follow_feedforward}')


def prune_mask(predicted, threshold):
    """
    Return the states the recursion keeps of predictions, and how many.

    Parameters
    ----------
    predicted : np.ndarray, shape (S,) or (B, S)
        Predicted state probabilities, one row per hand.
    threshold : float
        The prune threshold; a row with no state above it keeps those above 0.

    Returns
    -------
    (keep, n_active): bool array of ``predicted``'s shape, and the kept count per row (an int
    array of shape () or (B,)).

    """
    keep = predicted > threshold
    n_active = np.count_nonzero(keep, axis=-1)
    dead = n_active == 0
    if np.any(dead):
        keep = np.where(dead[..., None], predicted > 0, keep)
        n_active = np.count_nonzero(keep, axis=-1)
    return keep, n_active


class FingerEstimator:
    """Frame-by-frame finger synthesis from hand features with a fitted HierarchicalHMM."""

    def __init__(self, hhmm, output='likeliest', regression=True, smoothing=2.0,
                 prune_threshold=1e-100, output_threshold=1e-6, max_gap=15,
                 likelihood_window=1.0, follow_time=0.0, follow_feedforward=0.0, readout_blend=0):
        """
        Configure the estimator.

        Parameters
        ----------
        hhmm
            a fitted HierarchicalHMM.
        output
            one of OUTPUT_MODES.
        regression
            True for conditional means (eq. 6); False for the states' plain finger
            means (no dependence on h inside a state); ``'pooled'`` for the states' finger
            means moved by one gain shared by all states (:func:`pooled_regression`).
        smoothing
            switch-smoothing time constant in frames (0 disables).
        prune_threshold
            predicted probability below which a state is skipped (0: exact).
        output_threshold
            posterior below which a state is left out of the output (0: exact).
        max_gap
            consecutive missing frames after which the recursion restarts.
        likelihood_window
            time constant in frames of the exponential average of the phase and sub-model
            posteriors that picks the likeliest phase and sub-model (1: this frame's, as the
            paper); the finger weights are always this frame's alphas.
        follow_time
            time constant in frames of the critically damped follower the finger output
            passes through last (0: none), see
            :class:`~finger_synth.learn.readout.CriticalFollower`.
        follow_feedforward
            share 0..1 of the target's velocity fed forward into that follower (1: a ramp
            is followed without lag).
        readout_blend
            share 0..1 of the ridge read-out in the output (0: none), or -1
            (``LEARNED_BLEND``) for the share training learned for ``hhmm``; see
            :func:`ridge_blend`.

        """
        hhmm.check_fitted()
        _check_options(output, regression, smoothing, prune_threshold, output_threshold,
                       max_gap, likelihood_window, follow_time, follow_feedforward)
        self.hhmm = hhmm
        # The recursion runs on the model with its sub-models sorted by phase (the same model
        # when trained by ``train``), so that each phase's states are one contiguous block;
        # indices are mapped back to ``hhmm``'s in every output.
        self._model, self._submodel_order, self._state_order = hhmm.sorted_by_phase()
        self._identity_order = self._model is hhmm
        model = self._model
        self.output = output
        self.regression = regression if regression == 'pooled' else bool(regression)
        self.smoothing = float(smoothing)
        self.prune_threshold = float(prune_threshold)
        self.output_threshold = float(output_threshold)
        self.max_gap = int(max_gap)
        self.likelihood_window = float(likelihood_window)
        self.follow_time = float(follow_time)
        self.follow_feedforward = float(follow_feedforward)
        self._ridge = ridge_blend(hhmm, float(readout_blend))
        n_hand = int(hhmm.n_hand_features)
        self._n_hand = n_hand
        self._plain_means = np.ascontiguousarray(model.means_[:, n_hand:])
        # The mean over the states of their finger means: the output before any frame, and
        # the pose the synthesis node's fallback eases to.
        self.relaxed_pose = self._plain_means.mean(axis=0)
        if self.regression == 'pooled':
            # From the model as given (a phase-sorted copy may not carry the joint
            # covariances), offsets put into the recursion's state order.
            self._pooled_gain, offsets = pooled_regression(hhmm)
            self._pooled_offsets = offsets[self._state_order]
        self._index_decisions(hhmm, model)
        self.reset()

    def _index_decisions(self, hhmm, model):
        """Index arrays of the read-out's decisions (fixed per model)."""
        # Decisions are taken in the original sub-model order (ties as without sorting).
        self._phase_submodels = [np.flatnonzero(hhmm.submodel_phase_ == p)
                                 for p in range(N_PHASES)]
        self._all_submodels = np.arange(hhmm.n_submodels_)
        # The same for many rows at once (learn.estimator_batch): (K, 5) one-hot of each
        # sub-model's phase, and (5, K) each phase's candidates (all where it has none).
        self._phase_of_submodel = np.eye(N_PHASES)[hhmm.submodel_phase_]
        self._phase_candidates = self._phase_of_submodel.T > 0
        self._phase_candidates[~self._phase_candidates.any(axis=1)] = True
        self._submodel_rank = np.argsort(self._submodel_order)
        self._state_original_submodel = self._submodel_order[model.state_submodel_]
        span = np.maximum(model.submodel_length_ - 1, 1)[model.state_submodel_]
        self._position = (np.arange(model.n_states_) -
                          model.submodel_start_[model.state_submodel_]) / span

    def reset(self):
        """Forget the past: the next frame starts from the initial distribution."""
        self._alpha = None
        self._gap = 0
        self._last_submodel = -1
        self._smoother = SwitchSmoother(self.smoothing)
        self._decision_phase = None
        self._decision_submodel = None
        self._follower = (CriticalFollower(self.follow_time, self.follow_feedforward)
                          if self.follow_time > 0 else None)
        if self._ridge is not None:
            self._ridge.reset()

    @property
    def posterior(self):
        """Return the normalised state posterior alpha (S,), or the start distribution."""
        if self._alpha is None:
            return self.hhmm.start_probability()
        if self._identity_order:
            return self._alpha.copy()
        posterior = np.empty_like(self._alpha)
        posterior[self._state_order] = self._alpha
        return posterior

    # ------------------------------------------------------------------ per frame
    def filter(self, h):  # noqa: A003 - the name the contract and XMM use
        """
        Consume one hand frame and return the estimate.

        Parameters
        ----------
        h
            (H,) hand features; any non-finite value marks the frame missing.

        Returns
        -------
        EstimatorOutput.

        Raises
        ------
        ValueError: h of the wrong shape.

        """
        h = np.asarray(h, dtype=np.float64)
        if h.shape != (self._n_hand,):
            raise ValueError(f'h: expected shape ({self._n_hand},), got {h.shape}')
        if not np.isfinite(h).all():
            return self._missing()
        model = self._model
        predicted, keep, n_active = self._predicted()
        if n_active > _DENSE_SHARE * model.n_states_:
            # Most states carry mass: contiguous all-state kernels, pruned states masked.
            with np.errstate(divide='ignore'):
                weights = np.log(predicted)
            weights += model.emission_log_likelihood(h)
            if n_active < model.n_states_:
                weights[~keep] = -np.inf
            active = None
        else:
            active = keep.nonzero()[0]
            # predicted[active] > 0, so the log is finite.
            weights = model.emission_log_likelihood(h, active) + np.log(predicted[active])
        peak = weights.max() if n_active else -np.inf
        if not math.isfinite(peak):
            return self._missing()
        weights -= peak
        scaled = np.exp(weights, out=weights)
        total = scaled.sum()
        if active is None:
            scaled /= total
            alpha = scaled
        else:
            alpha = np.zeros(model.n_states_)
            alpha[active] = scaled / total
        self._alpha = alpha
        self._gap = 0
        return self._read_out(h, active, n_active, float(peak + math.log(total)), valid=True)

    def _predicted(self):
        """(S,) prediction, the states above the prune threshold and their count."""
        model = self._model
        predicted = (model.state_startprob_ if self._alpha is None
                     else model.predict_step(self._alpha))
        keep, n_active = prune_mask(predicted, self.prune_threshold)
        return predicted, keep, int(n_active)

    def _missing(self):
        self._gap += 1
        # Whatever the output does next starts from the held value (no velocity carried over).
        self._smoother.reentry = True
        if self._alpha is not None and self._gap > self.max_gap:
            self._alpha = None
            self._decision_phase = None
            self._decision_submodel = None
        elif self._alpha is not None:
            predicted = self._model.predict_step(self._alpha)
            self._alpha = predicted / predicted.sum()
        alpha = self._alpha if self._alpha is not None else self._model.state_startprob_
        n_active = int(np.count_nonzero(alpha))
        return self._read_out(None, None, n_active, float('nan'), valid=False)

    def _read_out(self, h, active, n_active, log_likelihood, valid):
        """Posteriors, decisions and fingers; ``active`` None means alpha is zero elsewhere."""
        model = self._model
        alpha = self._alpha if self._alpha is not None else model.state_startprob_
        if active is None:
            submodel_posterior = np.add.reduceat(alpha, model.submodel_start_)
            if not self._identity_order:
                original = np.empty_like(submodel_posterior)
                original[self._submodel_order] = submodel_posterior
                submodel_posterior = original
            phase_posterior = np.bincount(self.hhmm.submodel_phase_, submodel_posterior,
                                          minlength=N_PHASES)
        else:
            mass = alpha[active]
            phase_posterior = np.bincount(model.state_phase_[active], mass, minlength=N_PHASES)
            submodel_posterior = np.bincount(self._state_original_submodel[active], mass,
                                             minlength=model.n_submodels_)
        phase_score, submodel_score = self._decision_scores(phase_posterior,
                                                            submodel_posterior, valid)
        phase = int(first_maximum(phase_score))
        candidates = self._phase_submodels[phase]
        if candidates.size == 0:
            candidates = self._all_submodels
        original_submodel = int(candidates[first_maximum(submodel_score[candidates])])
        submodel = int(self._submodel_rank[original_submodel])
        first = int(model.submodel_start_[submodel])
        stop = first + int(model.submodel_length_[submodel])
        own_mass = alpha[first:stop]
        own_total = own_mass.sum()
        progress = float(own_mass @ self._position[first:stop] / own_total) \
            if own_total > 0 else 0.0

        if valid:
            if active is None:
                target = self._block_output(h, alpha, phase, first, stop)
            else:
                target = self._sparse_output(h, alpha, active, phase, first, stop)
            fingers = self._shape_output(h, target, submodel)
        else:
            held = self._smoother.previous
            if self._follower is not None and self._follower.position is not None:
                held = self._follower.hold()
            fingers = held.copy() if held is not None else self.relaxed_pose.copy()
            if self._ridge is not None:
                fingers = self._ridge.hold(fingers)
        return EstimatorOutput(
            fingers=fingers, phase_posterior=phase_posterior, phase=phase,
            submodel=original_submodel,
            label=str(model.submodel_label_[submodel]), progress=progress,
            log_likelihood=log_likelihood, valid=valid,
            submodel_posterior=submodel_posterior, n_active=n_active)

    def _shape_output(self, h, target, submodel):
        """(F,) fingers of a valid frame from its eq. 9 ``target``: smoothing, follower, ridge."""
        fingers = self._smoother.update(target, switched=(submodel != self._last_submodel))
        if self._follower is not None:
            fingers = self._follower.update(fingers)
        if self._ridge is not None:
            fingers = self._ridge.mix(h, fingers)
        self._last_submodel = submodel
        return fingers

    def _sparse_output(self, h, alpha, active, phase, first, stop):
        """Eq. 9 over the chosen states among the few ``active`` ones (gathered rows)."""
        model = self._model
        if self.output == 'mixture':
            chosen = active
        elif self.output == 'likeliest':
            chosen = active[model.state_phase_[active] == phase]
        else:
            chosen = np.arange(first, stop)
        if self.output_threshold > 0:
            chosen = chosen[alpha[chosen] >= self.output_threshold]
        if chosen.size == 0 or alpha[chosen].sum() <= 0:
            chosen = active
        weight = alpha[chosen]
        return weight @ self._state_means(h, chosen) / weight.sum()

    def _block_output(self, h, alpha, phase, first, stop):
        """
        Eq. 9 when most states carry mass: the chosen states are one contiguous block.

        alpha is zero off the active states, so weights over the whole block (zero below the
        output threshold) equal weights over the chosen active states.
        """
        model = self._model
        if self.output == 'mixture':
            start, end = 0, model.n_states_
        elif self.output == 'likeliest':
            start, end = (int(b) for b in model.phase_state_bounds_[phase:phase + 2])
        else:
            start, end = first, stop
        weight = alpha[start:end]
        if self.output_threshold > 0:
            weight = np.where(weight >= self.output_threshold, weight, 0.0)
        total = weight.sum()
        if end == start or total <= 0:
            start, weight = 0, alpha
            total = weight.sum()
        if np.count_nonzero(weight) <= _DENSE_SHARE * weight.shape[0]:
            used = np.flatnonzero(weight)
            return weight[used] @ self._state_means(h, used + start) / total
        if self.regression == 'pooled':
            return (weight @ self._pooled_offsets[start:start + weight.shape[0]] / total
                    + self._pooled_gain @ h)
        if self.regression:
            return model.weighted_conditional_mean(h, weight, start) / total
        return weight @ self._plain_means[start:start + weight.shape[0]] / total

    def _state_means(self, h, states):
        """(n, F) finger means of some states: conditional (eq. 6), pooled or plain."""
        if self.regression == 'pooled':
            return self._pooled_offsets[states] + self._pooled_gain @ h
        if self.regression:
            return self._model.conditional_means(h, states)
        return self._plain_means[states]

    def _decision_scores(self, phase_posterior, submodel_posterior, valid):
        """Exponentially averaged posteriors that pick the likeliest phase and sub-model."""
        if self.likelihood_window <= 1.0:
            return phase_posterior, submodel_posterior
        if self._decision_phase is None:
            if not valid:
                return phase_posterior, submodel_posterior
            self._decision_phase = phase_posterior.copy()
            self._decision_submodel = submodel_posterior.copy()
        elif valid:
            rate = 1.0 / self.likelihood_window
            self._decision_phase += rate * (phase_posterior - self._decision_phase)
            self._decision_submodel += rate * (submodel_posterior - self._decision_submodel)
        return self._decision_phase, self._decision_submodel

    # ------------------------------------------------------------------ convenience
    def filter_batch(self, hand_features):
        """
        Run :meth:`filter` over a sequence (continuing from the current state).

        Parameters
        ----------
        hand_features
            (T, H) hand features, NaN rows for missing frames.

        Returns
        -------
        BatchOutput with (T, ...) arrays and a list of T labels.

        """
        hand_features = np.asarray(hand_features, dtype=np.float64)
        if hand_features.ndim != 2 or hand_features.shape[1] != self._n_hand:
            raise ValueError(f'hand_features: expected shape (T, {self._n_hand}), got '
                             f'{hand_features.shape}')
        outputs = [self.filter(h) for h in hand_features]
        n_finger = self.hhmm.n_finger_features_
        n_sub = self.hhmm.n_submodels_

        def stack(name, shape, dtype=np.float64):
            if not outputs:
                return np.empty((0,) + shape, dtype=dtype)
            return np.array([getattr(o, name) for o in outputs], dtype=dtype)

        return BatchOutput(
            fingers=stack('fingers', (n_finger,)),
            phase_posterior=stack('phase_posterior', (N_PHASES,)),
            phase=stack('phase', (), np.int64),
            submodel=stack('submodel', (), np.int64),
            label=[o.label for o in outputs],
            progress=stack('progress', ()),
            log_likelihood=stack('log_likelihood', ()),
            valid=stack('valid', (), bool),
            submodel_posterior=stack('submodel_posterior', (n_sub,)))
