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
One frame of several FingerEstimators of one model as one array program (issue 13).

:meth:`FingerEstimator.filter` runs a hand's frame as some forty numpy calls on (S,) arrays, and
with six bodies the node paid each call's Python dispatch twelve times a frame, more than the
arithmetic. :func:`filter_hands` runs the recursion's array work for all B hands of a model at
once over (B, S) arrays: the banded prediction, the emissions (one pass over the quadratic
design), pruning, normalisation, the sub-model and phase posteriors, the decisions, the
progress and eq. 9, and then the output tail: the switch smoothing hand by hand (a few
scalars of state), the followers and the ridge blend as one step again.

The emissions are those of the states that carry mass in any of the hands (gathered rows of
the design, one product for all B), or of all states when that union is more than half of
them. The numbers are those of ``filter`` up to rounding (within 1e-12 in the tests): each
hand's own path gathers or masks by its own count of active states, and some sums run in
another order. A hand whose frame is missing (any non-finite feature) or
whose emissions vanish everywhere goes through its own ``filter``, which handles it.

This module is the estimator's companion: it reads and sets the estimator's recursion state
(``_alpha``, ``_gap``, ``_last_submodel``) and its read-out parts (``_decision_scores``,
``_smoother``, ``_follower``, ``_ridge``, or ``_shape_output`` whole) as ``filter`` does.
"""

from finger_synth.learn.decision_ties import first_maximum
from finger_synth.learn.estimator import prune_mask
from finger_synth.learn.estimator_output import EstimatorOutput
from finger_synth.learn.readout import follow_many
from finger_synth.learn.ridge_readout import mix_many
import numpy as np

# When the states that carry mass in any of the hands are at most this share of all, the
# emissions are computed for those only (gathered rows of the design); above it, for all.
_UNION_SHARE = 0.5


def batch_key(estimator) -> tuple:
    """
    Return what estimators must share to run in one :func:`filter_hands` call.

    The model and the options of the array work; the tail's options (smoothing, follower,
    ridge, likelihood window) may differ per estimator. Estimators of one model run on equal
    phase-sorted arrays (:meth:`HierarchicalHMM.sorted_by_phase` is deterministic), so the
    first one's serve all.
    """
    return (id(estimator.hhmm), estimator.output, estimator.regression,
            estimator.prune_threshold, estimator.output_threshold)


def filter_hands(estimators, hand_frames) -> list:
    """
    ``[e.filter(h) for e, h in zip(estimators, hand_frames)]`` in one array step.

    Parameters
    ----------
    estimators
        B FingerEstimators with one :func:`batch_key`.
    hand_frames
        (B, H) hand features, one row per estimator; a row with any non-finite value is that
        hand's missing frame.

    Returns
    -------
    list of B EstimatorOutput, in the order of ``estimators``.

    Raises
    ------
    ValueError: estimators of different keys, or frames of the wrong shape (before any
        estimator moves).

    """
    estimators = list(estimators)
    hand_frames = np.asarray(hand_frames, dtype=np.float64)
    if not estimators:
        return []
    n_hand = estimators[0]._n_hand
    if hand_frames.shape != (len(estimators), n_hand):
        raise ValueError(f'hand_frames: expected shape ({len(estimators)}, {n_hand}), got '
                         f'{hand_frames.shape}')
    key = batch_key(estimators[0])
    if any(batch_key(e) != key for e in estimators):
        raise ValueError('filter_hands: the estimators differ in model or array options')
    outputs = [None] * len(estimators)
    rows = np.flatnonzero(np.isfinite(hand_frames).all(axis=1))
    if rows.size:
        stepped = _step([estimators[i] for i in rows], hand_frames[rows])
        for i, output in zip(rows, stepped):
            outputs[i] = output
    for i, (estimator, h) in enumerate(zip(estimators, hand_frames)):
        if outputs[i] is None:
            outputs[i] = estimator.filter(h)
    return outputs


def _step(estimators, hand_frames):
    """Return the outputs of finite (B, H) frames; None for a hand whose weights all vanish."""
    first = estimators[0]
    model = first._model
    predicted = _predictions(estimators, model)
    keep, n_active = prune_mask(predicted, first.prune_threshold)
    union = keep.any(axis=0)
    columns = None
    if np.count_nonzero(union) <= _UNION_SHARE * model.n_states_:
        # Few states carry mass in any hand: the emissions of those only.
        columns = np.flatnonzero(union)
        predicted, keep = predicted[:, columns], keep[:, columns]
    with np.errstate(divide='ignore'):
        weights = np.log(predicted)
    weights += model.emission_log_likelihood(hand_frames, columns)
    weights[~keep] = -np.inf
    peak = weights.max(axis=1)
    # A hand whose weights all vanish goes through its own filter (a missing frame there).
    good = np.flatnonzero(np.isfinite(peak))
    outputs = [None] * len(estimators)
    if not good.size:
        return outputs
    if good.size < len(estimators):
        estimators = [estimators[b] for b in good]
        hand_frames, weights, peak = hand_frames[good], weights[good], peak[good]
        n_active = n_active[good]
    weights -= peak[:, None]
    scaled = np.exp(weights, out=weights)
    total = scaled.sum(axis=1)
    log_likelihood = peak + np.log(total)
    if columns is None:
        alpha = scaled / total[:, None]
    else:
        alpha = np.zeros((len(estimators), model.n_states_))
        alpha[:, columns] = scaled / total[:, None]
    submodel_posterior, phase_posterior, phase, submodel, original, progress = \
        _decisions(estimators, model, alpha)
    target = _targets(first, model, hand_frames, alpha, phase, submodel)
    for b, estimator in enumerate(estimators):
        estimator._alpha = alpha[b]
        estimator._gap = 0
    fingers = _shape_outputs(estimators, hand_frames, target, submodel)
    for b, estimator in enumerate(estimators):
        sub = int(submodel[b])
        outputs[good[b]] = EstimatorOutput(
            fingers=fingers[b], phase_posterior=phase_posterior[b], phase=int(phase[b]),
            submodel=int(original[b]), label=str(model.submodel_label_[sub]),
            progress=float(progress[b]), log_likelihood=float(log_likelihood[b]), valid=True,
            submodel_posterior=submodel_posterior[b], n_active=int(n_active[b]))
    return outputs


def _tail_key(estimator) -> tuple:
    """Return what the output tails of estimators must share to run as one step."""
    ridge = estimator._ridge
    return (estimator.smoothing, estimator.follow_time, estimator.follow_feedforward,
            None if ridge is None else (ridge.blend, ridge.follow_time))


def _shape_outputs(estimators, hand_frames, targets, submodels):
    """
    (B, F) fingers from (B, F) eq. 9 targets: each estimator's ``_shape_output``.

    The switch smoothing runs hand by hand (its state is a few scalars); the followers and
    the ridge blend run as one array step when the estimators' tails share their options.
    """
    if any(_tail_key(e) != _tail_key(estimators[0]) for e in estimators):
        return np.array([e._shape_output(h, t, int(s)) for e, h, t, s
                         in zip(estimators, hand_frames, targets, submodels)])
    fingers = np.array([e._smoother.update(t, switched=(s != e._last_submodel))
                        for e, t, s in zip(estimators, targets, submodels)])
    if estimators[0]._follower is not None:
        fingers = follow_many([e._follower for e in estimators], fingers)
    if estimators[0]._ridge is not None:
        fingers = mix_many([e._ridge for e in estimators], hand_frames, fingers)
    for estimator, submodel in zip(estimators, submodels):
        estimator._last_submodel = int(submodel)
    return fingers


def _predictions(estimators, model):
    """(B, S) predicted state probabilities of each estimator's next frame."""
    start = model.state_startprob_
    started = [e._alpha is not None for e in estimators]
    if not any(started):
        return np.tile(start, (len(estimators), 1))
    predicted = model.predict_rows(np.array([e._alpha if s else start
                                             for e, s in zip(estimators, started)]))
    for b, s in enumerate(started):
        if not s:
            predicted[b] = start
    return predicted


def _decisions(estimators, model, alpha):
    """
    Posteriors and decisions of (B, S) ``alpha``, as ``FingerEstimator._read_out``.

    Returns (B, K) sub-model and (B, 5) phase posteriors (the model as given's sub-model
    order), the likeliest phase, sub-model (the recursion's order) and sub-model (the given
    order) per row, and the (B,) progress within that sub-model.
    """
    first = estimators[0]
    sorted_posterior = np.add.reduceat(alpha, model.submodel_start_, axis=1)
    if first._identity_order:
        submodel_posterior = sorted_posterior
    else:
        submodel_posterior = np.empty_like(sorted_posterior)
        submodel_posterior[:, first._submodel_order] = sorted_posterior
    phase_posterior = submodel_posterior @ first._phase_of_submodel
    phase_score, submodel_score = phase_posterior, submodel_posterior
    if any(e.likelihood_window > 1.0 for e in estimators):
        scores = [e._decision_scores(p, s, True)
                  for e, p, s in zip(estimators, phase_posterior, submodel_posterior)]
        phase_score = np.array([p for p, _ in scores])
        submodel_score = np.array([s for _, s in scores])
    phase = first_maximum(phase_score)
    # The first maximum among the phase's candidates, as the hand's filter takes it.
    original = first_maximum(np.where(first._phase_candidates[phase], submodel_score, -np.inf))
    submodel = first._submodel_rank[original]
    rows = np.arange(len(alpha))
    own_total = sorted_posterior[rows, submodel]
    own_position = np.add.reduceat(alpha * first._position, model.submodel_start_,
                                   axis=1)[rows, submodel]
    with np.errstate(invalid='ignore', divide='ignore'):
        progress = np.where(own_total > 0, own_position / own_total, 0.0)
    return submodel_posterior, phase_posterior, phase, submodel, original, progress


def _targets(first, model, hand_frames, alpha, phase, submodel):
    """(B, F) eq. 9 targets over each row's chosen states, as ``_block_output``."""
    if first.output == 'mixture':
        weight = alpha
    elif first.output == 'likeliest':
        weight = np.where(model.state_phase_[None, :] == phase[:, None], alpha, 0.0)
    else:
        weight = np.where(model.state_submodel_[None, :] == submodel[:, None], alpha, 0.0)
    if first.output_threshold > 0:
        weight = np.where(weight >= first.output_threshold, weight, 0.0)
    total = weight.sum(axis=1)
    empty = ~(total > 0)
    if empty.any():
        # No chosen state carries mass: all states, unthresholded (as filter).
        weight = np.where(empty[:, None], alpha, weight)
        total = weight.sum(axis=1)
    if first.regression == 'pooled':
        return weight @ first._pooled_offsets / total[:, None] + \
            hand_frames @ first._pooled_gain.T
    if first.regression:
        return model.weighted_conditional_mean_rows(hand_frames, weight) / total[:, None]
    return weight @ first._plain_means / total[:, None]
