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
The methods the cross-validation compares, and the settings of ours and the paper's.

Each method has ``name``, ``with_classes``, ``fit(takes, hands, cache)`` on the training takes
of a fold and ``predict(held, side, classes, features)`` returning fingers (T', 20) radians
and class weights (T', C) for one hand of a held-out take
(:class:`~finger_synth.evaluation.protocol.HeldOutTake`; ``features(spec_dict, side)`` gives
its streamed hand features). :func:`default_methods`: ``finger_synth`` (our settings,
possibly chosen per fold by :mod:`finger_synth.evaluation.tuning` on inner folds of the
training takes), ``paper`` (the paper's variant as written, :data:`PAPER_TRAINING` and
:data:`PAPER_ESTIMATOR`), ``mean_pose``, ``nearest_neighbour`` and ``segment_search`` (see
:mod:`finger_synth.evaluation.baselines`).
"""

import copy
import json

from finger_synth.evaluation import baselines
from finger_synth.evaluation import scoring
from finger_synth.learn.feature_streams import HandFeatureStream
from finger_synth.learn.features import hand_features_of
from finger_synth.learn.readout_defaults import READOUT
from finger_synth.learn.training import fitted_spec
from finger_synth.learn.training import train_takes
from finger_synth.learn.training_params import PAPER_PARAMS
from finger_synth.learn.training_params import TrainingParams
from finger_synth.learn.wrist_signal import wrist_signal
from finger_synth.motion.sides import hand_sides
import numpy as np

# The paper's variant, as written (training.PAPER_PARAMS: its h_t without smoothing,
# finger-only clustering with k at the elbow, one finger output per cluster from the
# representative, the HHMM's own defaults a = 0.5), read out by equation 9 over the
# likeliest phase, no switch smoothing, no likelihood window.
PAPER_TRAINING = json.loads(json.dumps(PAPER_PARAMS))
PAPER_ESTIMATOR = {'output': 'likeliest', 'smoothing': 0.0, 'likelihood_window': 1.0,
                   'regression': True}
# Our settings when no tuning runs (``--tune none``), and the training of the unsmoothed
# row: what ``finger_synth train`` and the node ship, TrainingParams' own defaults and
# readout_defaults.READOUT (a test holds them equal), so that the tables measure what a user
# runs. The training was picked on development corpora of other seeds (7, 8), see
# tuning.DEFAULT_TRAINING_GRID; the read-out's reasons are in readout_defaults. The read-out
# follower (FingerEstimator follow_time, follow_feedforward) and a shorter switch smoothing
# were chosen on the joerg and solo corpora of seed 0 (kfold:3): jerk ratio 54 -> 18 (joerg)
# and 12 -> 1.1 (solo) for +0.2 deg RMSE at the same lag. The switch smoothing is what lags
# (3 frames with 2, 1.5 to 2 without); the follower without feed-forward costs 2 frames of lag
# per frame of time constant, with full feed-forward none on a ramp.
# 0.4 of the output from a ridge read-out fitted under simulated sensor noise (readout_ridge,
# readout_blend; learn.ridge_readout): lower RMSE than without on both real takes (blocks:4)
# and the joerg and solo corpora of seeds 0 and 1 (leave-one-take-out; seed 0 also kfold:3),
# no more lag, the joerg jerk halved; 0.5 and more help the real takes further but cost the
# joerg corpus of seed 1 (README, "Tried on real captures").
OURS_TRAINING = {}
OURS_ESTIMATOR = dict(READOUT)


def stream_features(sensor, side, spec):
    """Return (T', H) hand features computed frame by frame by the streaming function."""
    stream = HandFeatureStream(side, spec)
    return np.array([stream.update(sensor.frame(i)) for i in range(len(sensor))])


def output_class_weights(estimator, outputs, classes):
    """
    Return (T, C) output weight per frame and class for an HHMM estimator's outputs.

    The weight of a frame is the normalised posterior of the sub-models whose states make
    its output (the likeliest phase's for ``output='likeliest'``, the likeliest sub-model for
    ``'submodel'``, all for ``'mixture'``), summed per class label; held frames get zeros.
    """
    hhmm = estimator.hhmm
    column = {name: i for i, name in enumerate(classes)}
    label_column = np.array([column.get(str(label), -1) for label in hhmm.submodel_label_])
    labelled = label_column >= 0
    weights = np.zeros((len(outputs), len(classes)))
    for t, out in enumerate(outputs):
        if not out.valid:
            continue
        mass = np.asarray(out.submodel_posterior, dtype=float).copy()
        if estimator.output == 'likeliest':
            mass[hhmm.submodel_phase_ != out.phase] = 0.0
        elif estimator.output == 'submodel':
            mass[:] = 0.0
            mass[out.submodel] = 1.0
        total = mass.sum()
        if total <= 0:
            continue
        np.add.at(weights[t], label_column[labelled], mass[labelled] / total)
    return weights


class HHMMMethod:
    """
    The hierarchical HMM with given training and estimator settings.

    Parameters
    ----------
    name
        the report's name for it.
    training
        TrainingParams overrides (dict; ``hhmm`` merged key by key).
    estimator
        FingerEstimator keyword arguments.
    tuner
        optional callable ``(train_takes, hands) -> (training, estimator, info)``
        run per fold on the training takes only (inner cross-validation).

    """

    with_classes = True

    def __init__(self, name, training=None, estimator=None, tuner=None):
        """Store the settings."""
        self.name = name
        self.training = training or {}
        self.estimator = estimator or {}
        self.tuner = tuner
        self.fold_settings = []

    def fit(self, takes, hands, cache):
        """Train (or reuse from ``cache`` a model trained with the same settings)."""
        training, estimator, info = self.training, self.estimator, None
        if self.tuner is not None:
            training, estimator, info = self.tuner(takes, hands)
        self.current_estimator = estimator
        self.model = cached_model(takes, hands, training, cache)
        self.fold_settings.append({'training': training, 'estimator': estimator,
                                   'tuning': info, 'readout_share': self.model.metadata[
                                       'summary'].get('readout_share')})
        return self

    def predict(self, held, side, classes, features):
        """Return fingers (T', 20) and class weights (T', C) for one held-out hand."""
        estimator = self.model.estimator(side, **self.current_estimator)
        outputs = [estimator.filter(h) for h in features(self.model.feature_spec, side)]
        fingers = np.array([out.fingers for out in outputs])
        return fingers, output_class_weights(estimator, outputs, classes)


def merged_params(training):
    """Return TrainingParams from overrides (``hhmm`` merged over the defaults)."""
    training = copy.deepcopy(training or {})
    return TrainingParams.from_dict(training)


def cached_model(takes, hands, training, cache):
    """Train a FingerModel on ``takes`` once per (take set, hands, settings)."""
    take_key = (tuple(t.name for t in takes), hands)
    if cache.get('_takes') != take_key:
        cache.clear()  # a new fold: keep memory to one fold's models
        cache['_takes'] = take_key
    key = json.dumps(training, sort_keys=True)
    if key not in cache:
        cache[key] = train_takes(takes, hands, merged_params(training), progress=False)
    return cache[key]


class MeanPoseMethod:
    """Mean training finger pose (no class)."""

    name = 'mean_pose'
    with_classes = False

    def fit(self, takes, hands, cache):
        """Average the training fingers per hand."""
        self.models = {side: baselines.MeanPoseBaseline().fit(
            np.concatenate([t.fingers[side] for t in takes])) for side in hand_sides(hands)}
        return self

    def predict(self, held, side, classes, features):
        """Return the mean pose on every delivered frame and zero class weights."""
        fingers, _ = self.models[side].predict(len(held.frame_index))
        return fingers, np.zeros((len(fingers), len(classes)))


class NearestNeighbourMethod:
    """Per-frame k-NN on h_t (streaming features, as the HHMM sees them)."""

    name = 'nearest_neighbour'
    with_classes = True

    def __init__(self, n_neighbors=5):
        """Store k."""
        self.n_neighbors = n_neighbors

    def fit(self, takes, hands, cache):
        """Fit one k-NN per hand on the training takes' noise-free features."""
        self.spec, _ = fitted_spec(takes, TrainingParams())
        self.models = {}
        for side in hand_sides(hands):
            hand = np.concatenate(hand_features_of([t.skeleton for t in takes], side, self.spec))
            fingers = np.concatenate([t.fingers[side] for t in takes])
            labels = np.concatenate([np.asarray(t.labels, dtype=object) for t in takes])
            self.models[side] = baselines.NearestNeighbourBaseline(self.n_neighbors).fit(
                hand, fingers, labels)
        return self

    def predict(self, held, side, classes, features):
        """Return k-NN fingers and the neighbours' majority class per frame."""
        fingers, labels = self.models[side].predict(features(self.spec.to_dict(), side))
        return fingers, scoring.label_weights(labels, classes)


def _take_segments(skeleton, side, params, spec):
    """Segments (start, end) of one hand of a take, cut as training cuts them."""
    return [(s.start, s.end) for s in params.segment(wrist_signal(skeleton, side, spec))]


class SegmentSearchMethod:
    """Offline segment search by wrist DTW distance (Joerg et al. 2012 style)."""

    name = 'segment_search'
    with_classes = True

    def __init__(self, n_candidates=5, continuity_weight=1.0, orientation_weight=0.5):
        """Store the search settings."""
        self.n_candidates = n_candidates
        self.continuity_weight = continuity_weight
        self.orientation_weight = orientation_weight
        self.params = TrainingParams()

    def _arm(self, skeleton, side):
        return baselines.wrist_arm_features(skeleton.positions, skeleton.orientations, side,
                                            self.orientation_weight)

    def fit(self, takes, hands, cache):
        """Cut the training takes into segments and index them per hand."""
        spec = self.params.feature_spec()
        self.models = {}
        for side in hand_sides(hands):
            segments = []
            for take in takes:
                arm = self._arm(take.skeleton, side)
                for start, end in _take_segments(take.skeleton, side, self.params, spec):
                    named = [x for x in take.labels[start:end] if x]
                    label = (max(set(named), key=named.count)
                             if 2 * len(named) >= end - start else '')
                    segments.append(baselines.MotionSegment(
                        arm[start:end], take.fingers[side][start:end], label))
            self.models[side] = baselines.SegmentSearchBaseline(
                self.n_candidates, self.continuity_weight).fit(segments)
        return self

    def predict(self, held, side, classes, features):
        """Segment the whole held-out take, match each segment, return fingers per frame."""
        spec = self.params.feature_spec()
        arm = self._arm(held.sensor, side)
        cuts = _take_segments(held.sensor, side, self.params, spec)
        fingers, labels, _ = self.models[side].predict([arm[a:b] for a, b in cuts])
        return fingers, scoring.label_weights(labels, classes)


def default_methods(ours_training=None, ours_estimator=None, tuner=None, baselines_too=True):
    """Return the methods of a full evaluation, ours first."""
    methods = [HHMMMethod('finger_synth', ours_training, ours_estimator, tuner),
               HHMMMethod('finger_synth_unsmoothed', ours_training,
                          dict(ours_estimator or {}, smoothing=0.0, follow_time=0.0)),
               HHMMMethod('paper', PAPER_TRAINING, PAPER_ESTIMATOR)]
    if baselines_too:
        methods += [MeanPoseMethod(), NearestNeighbourMethod(), SegmentSearchMethod()]
    return methods
