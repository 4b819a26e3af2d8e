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
Cross-validated evaluation: hold out takes, train on the rest, stream the held-out take.

Each fold trains every method on the training takes only, then records each held-out take
with the simulated sensor (:class:`~finger_synth.sensor.simulator.SimulatedSensor`, seeded
per take so every method sees the same noisy frames, dropped frames and lost joints) and
feeds it frame by frame, through the streaming hand features
(:class:`~finger_synth.learn.feature_streams.HandFeatureStream`), to the online methods; the
offline segment search alone sees the whole held-out take. Ground truth is the take's captured
finger angles on the frames the sensor delivered. Scoring is
:mod:`finger_synth.evaluation.scoring`.

Hand votes (``hand_votes``, fixed to ``'engagement'`` by the evaluate command): each hand's
class weights are scaled by :func:`~finger_synth.evaluation.scoring.hand_engagement` before
the two hands are added, from the held-out take's own streamed wrist distance from rest and
wrist speed (:func:`engagement_streams`: :class:`HandFeatureStream` with the groups
``distance`` and ``wrist_velocity``, the rest being the mean rest of the fold's training
takes, as training stores it). The same rule scores every method with classes, and the inner
folds of the tuner. ``'sum'`` adds the hands unweighted (the rule before).

The methods compared, and our and the paper's settings, are in
:mod:`finger_synth.evaluation.methods`; the folds (leave one take out, k folds, blocks of a
take) come from :mod:`finger_synth.learn.take_folds`.
"""

import json
import sys
import time

from finger_synth.evaluation import scoring
from finger_synth.evaluation.methods import MeanPoseMethod
from finger_synth.evaluation.methods import stream_features
from finger_synth.learn.features import HandFeatureSpec
from finger_synth.learn.training import fitted_spec
from finger_synth.learn.training_params import TrainingParams
from finger_synth.motion.sides import hand_sides
from finger_synth.sensor.simulator import SensorNoise
from finger_synth.sensor.simulator import SimulatedSensor
import numpy as np


class HeldOutTake:
    """
    A take as the simulated sensor delivers it, with what scoring needs.

    Attributes
    ----------
    take
        the :class:`~finger_synth.learn.takes.Take` (ground truth).
    sensor
        the degraded SensorSkeleton (T' <= T frames).
    frame_index
        (T',) int, the take's frame number of each delivered frame.
    gestures
        list of :class:`~finger_synth.evaluation.scoring.Gesture`.

    """

    def __init__(self, take, seed, noise=None):
        """Record ``take`` with the simulated sensor seeded by ``seed``."""
        self.take = take
        sensor = SimulatedSensor(SensorNoise() if noise is None else noise, seed)
        self.sensor = sensor.apply(take.skeleton)
        times = np.asarray(take.skeleton.times)
        self.frame_index = np.searchsorted(times, self.sensor.times)
        self.gestures = scoring.gestures_from_frame_labels(take.name, take.labels)
        self._engagement = {}

    def engagement(self, side, rest_wrist):
        """Return this hand's vote scale (T',) (see :func:`engagement_streams`)."""
        key = (side, tuple(np.asarray(rest_wrist[side], float).tolist()))
        if key not in self._engagement:
            self._engagement[key] = hand_vote_scale(self.sensor, self.frame_index,
                                                    self.gestures, side, rest_wrist)
        return self._engagement[key]

    def truth(self, side):
        """Return the captured fingers (T', 20) radians on the delivered frames."""
        return self.take.fingers[side][self.frame_index]


ENGAGEMENT_GROUPS = ('distance', 'wrist_velocity')
HAND_VOTES = ('engagement', 'sum')


def hand_vote_scale(sensor, frame_index, gestures, side, rest_wrist):
    """
    Return a hand's vote scale (T',) on the delivered frames: the evaluation's decision rule.

    ``sensor`` is the SensorSkeleton as delivered (T' frames), ``frame_index`` (T',) the
    take's frame number of each, ``gestures`` the take's labelled gestures; see
    :func:`engagement_streams` and :func:`~finger_synth.evaluation.scoring.hand_engagement`.
    """
    distance, speed = engagement_streams(sensor, side, rest_wrist)
    return scoring.hand_engagement(distance, speed, frame_index, gestures)


def engagement_streams(sensor, side, rest_wrist):
    """
    Return a hand's streamed wrist distance from rest (T',) and wrist speed (T',).

    Parameters
    ----------
    sensor
        SensorSkeleton as delivered (T' frames).
    side
        ``'left'`` or ``'right'``.
    rest_wrist
        dict side -> (3,) rest wrist, arm lengths (the training rest).

    Returns
    -------
    (distance arm lengths, speed arm lengths / s), NaN where the arm is lost;
    computed frame by frame (no look-ahead), smoothed as the default features are.

    """
    spec = TrainingParams().feature_spec(
        {k: [float(x) for x in v] for k, v in rest_wrist.items()})
    spec = HandFeatureSpec.from_dict(dict(spec.to_dict(), groups=list(ENGAGEMENT_GROUPS),
                                          weights={}))
    values = stream_features(sensor, side, spec)
    return values[:, 0], np.linalg.norm(values[:, 1:4], axis=1)


def evaluate(takes, methods, folds, hands='both', sensor_seed=0, noise=None, progress=True,
             keep_outputs=None, hand_votes='engagement', source_names=None):
    """
    Run the cross-validation and return the report dict.

    Parameters
    ----------
    takes : list[Take]
        From :func:`finger_synth.learn.takes.load_takes`.
    methods : list
        list of method objects (:func:`~finger_synth.evaluation.methods.default_methods`).
    folds : list[tuple]
        list of (train indices, held-out indices).
    hands : str
        'left', 'right' or 'both'.
    sensor_seed : int
        base seed; take i is recorded with seed ``sensor_seed + i``.
    noise : SensorNoise or None
        SensorNoise (default: SensorNoise()).
    progress : bool
        fold-by-fold progress on stderr.
    keep_outputs : dict or None
        optional dict filled with per (take, side) outputs for plots.
    hand_votes : str
        ``'engagement'`` (votes scaled by engagement, module docstring) or ``'sum'``.
    source_names : dict or None
        optional held-out take name -> the take it was cut from (:func:`take_blocks`), the
        ``source`` of its per-take row.

    Returns
    -------
    dict
        The first method's figures at top level, the others' in ``baselines``; every
        method's figures include ``finger_rmse_ratio`` against the mean pose of the same fold
        and the motion figures of :func:`~finger_synth.evaluation.motion_scoring.motion_figures`.

    """
    if hand_votes not in HAND_VOTES:
        raise ValueError('hand_votes must be one of %s, got %r' % (HAND_VOTES, hand_votes))
    started = time.perf_counter()
    classes = sorted({label for take in takes for label in take.labels if label})
    dt = 1.0 / float(getattr(takes[0].skeleton, 'rate', 30.0) or 30.0)
    scores = {m.name: scoring.MethodScore(classes, dt) for m in methods}
    cache = {}
    for k, (train_index, test_index) in enumerate(folds):
        fold_start = time.perf_counter()
        training = [takes[i] for i in train_index]
        for method in methods:
            method.fit(training, hands, cache)
        rest = fitted_spec(training, TrainingParams())[0].rest_wrist
        fold_mean = MeanPoseMethod().fit(training, hands, cache)
        for i in test_index:
            held = HeldOutTake(takes[i], sensor_seed + i, noise)
            features = _streamed_features(held)
            for method in methods:
                per_side = []
                for side in hand_sides(hands):
                    fingers, weights = method.predict(held, side, classes, features)
                    per_side.append((side, fingers, weights))
                if keep_outputs is not None:
                    _keep_outputs(keep_outputs, held, method.name, per_side)
                reference = np.concatenate(
                    [fold_mean.predict(held, side, [], None)[0] for side in hand_sides(hands)],
                    axis=1)
                score_take(scores[method.name], held, per_side,
                           rest if hand_votes == 'engagement' else None, reference,
                           source_names.get(held.take.name) if source_names else None)
        _progress(progress, 'fold %d/%d: held out %s, %.1f s'
                  % (k + 1, len(folds), ','.join(takes[i].name for i in test_index),
                     time.perf_counter() - fold_start))
    report = _assemble(methods, scores, classes, hands, sensor_seed, folds)
    report['hand_votes'] = hand_votes
    report['decision_rule'] = (scoring.DECISION_RULE if hand_votes == 'engagement' else
                               'a labelled gesture is estimated as the class holding most '
                               'output weight summed over its labelled frames, both hands '
                               'added unweighted; ties to the first class')
    report['seconds'] = round(time.perf_counter() - started, 2)
    return report


def _streamed_features(held):
    """Return ``features(spec_dict, side)``: ``held``'s streamed hand features, computed once."""
    feature_cache = {}

    def features(spec_dict, side):
        key = (json.dumps(spec_dict, sort_keys=True), side)
        if key not in feature_cache:
            feature_cache[key] = stream_features(
                held.sensor, side, HandFeatureSpec.from_dict(spec_dict))
        return feature_cache[key]

    return features


def _keep_outputs(keep_outputs, held, method_name, per_side):
    """Store one method's fingers per (take, side), with the truth and delivered frames."""
    for side, fingers, _ in per_side:
        outputs = keep_outputs.setdefault((held.take.name, side), {})
        outputs[method_name] = fingers
        outputs['_truth'] = held.truth(side)
        outputs['_frames'] = held.frame_index


def score_take(score, held, per_side, rest_wrist=None, reference=None, source=None):
    """
    Score both hands of a held-out take as one take: weights add, frames concatenate.

    With ``rest_wrist`` (dict side -> (3,), the training rest) each hand's weights are first
    scaled by its engagement (:meth:`HeldOutTake.engagement`); without, they add unweighted.
    ``reference`` (T', 20 per hand) is the fold's mean pose on the same frames.
    """
    if rest_wrist is None:
        weights = sum(w for _, _, w in per_side)
    else:
        weights = sum(held.engagement(side, rest_wrist)[:, None] * w
                      for side, _, w in per_side)
    fingers = np.concatenate([f for _, f, _ in per_side], axis=1)
    truth = np.concatenate([held.truth(side) for side, _, _ in per_side], axis=1)
    score.add_take(held.take.name, fingers, truth, held.frame_index, weights, held.gestures,
                   reference, source)


def _assemble(methods, scores, classes, hands, sensor_seed, folds):
    first = methods[0]
    report = {'protocol': None, 'classes': classes, 'hands': hands,
              'sensor_seed': sensor_seed, 'folds': len(folds), 'method': first.name}
    report.update(scores[first.name].summary(first.with_classes))
    report['baselines'] = {m.name: scores[m.name].summary(m.with_classes)
                           for m in methods[1:]}
    report['settings'] = {m.name: getattr(m, 'fold_settings', None) for m in methods
                          if getattr(m, 'fold_settings', None)}
    return report


def _progress(enabled, message):
    if enabled:
        print('evaluate: ' + message, file=sys.stderr, flush=True)
