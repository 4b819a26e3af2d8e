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
Choosing what the paper left open, by cross-validation on the training takes only.

A :class:`GridTuner` is given the training takes of one outer fold. It splits them into
inner folds, trains one model per inner fold and *training* setting (feature weights,
variance regularisation, clustering: what needs a new model), and scores every *runtime*
setting on the inner held-out takes with the same simulated sensor the outer evaluation
uses. Runtime settings need no retraining: FingerEstimator options (output mode,
regression, smoothing) and the HHMM's transition hyperparameters (``self_transition``,
``exit_probability``), which are set (``set_params``) on a copy of the fitted model.

The choice rule is fixed: the highest inner estimation rate; among settings within
``rate_tolerance`` of it, the smallest ``rmse_deg + jerk_weight * |log10(jerk_ratio)|``
(degrees of error traded against decades of jerk away from the captured motion's).
The outer held-out take is never seen.
"""

import copy
import itertools
import json
import math

from finger_synth.evaluation import methods
from finger_synth.evaluation import protocol
from finger_synth.evaluation import scoring
from finger_synth.learn import take_folds
from finger_synth.learn.features import HandFeatureSpec
from finger_synth.learn.hhmm import HierarchicalHMM
from finger_synth.learn.hhmm_params import TRANSITION_PARAMS
from finger_synth.learn.training import train_takes
from finger_synth.motion.sides import hand_sides
import numpy as np


def expand_grid(grid):
    """Return the list of dicts of every combination of a dict of lists (``{}`` -> [{}])."""
    keys = sorted(grid)
    return [dict(zip(keys, values)) for values in itertools.product(*(grid[k] for k in keys))]


def with_transitions(model, settings):
    """
    Return ``model`` with the HHMM transition hyperparameters in ``settings`` swapped in.

    Gaussians and structure are kept; only the banded transitions are rebuilt.
    """
    changes = {k: settings[k] for k in TRANSITION_PARAMS if k in settings}
    if not changes:
        return model
    copied = copy.copy(model)
    copied.hands = {}
    for side, hhmm in model.hands.items():
        copied.hands[side] = HierarchicalHMM.from_arrays(hhmm.to_arrays()).set_params(**changes)
    return copied


def estimator_options(settings):
    """Return the FingerEstimator keyword arguments of a runtime setting."""
    return {k: v for k, v in settings.items() if k not in TRANSITION_PARAMS}


def score_runtime_settings(model, held_takes, hands, classes, runtime_grid, sensor_seed=0,
                           noise=None, base_index=0):
    """
    Score each runtime setting of one model on some held-out takes.

    Parameters
    ----------
    model
        a FingerModel trained without these takes.
    held_takes
        list of Take to stream through the simulated sensor.
    hands
        'left', 'right' or 'both'.
    classes
        class names for the confusion.
    runtime_grid
        list of dicts (estimator options and transition keys).
    sensor_seed
        base seed, take k recorded with ``sensor_seed + base_index + k``.
    noise
        SensorNoise for the simulated sensor.
    base_index
        offset of these takes' seeds.

    Returns
    -------
    list (one per setting) of :class:`~finger_synth.evaluation.scoring.MethodScore`.

    """
    dt = 1.0 / 30.0
    # The outer protocol's decision rule: hands weighted by engagement around the rest the
    # model was trained with (the inner training takes' mean rest).
    rest_wrist = model.feature_spec['rest_wrist']
    scores = [scoring.MethodScore(classes, dt) for _ in runtime_grid]
    helds = [protocol.HeldOutTake(take, sensor_seed + base_index + k, noise)
             for k, take in enumerate(held_takes)]
    features = {}
    for held in helds:
        for side in hand_sides(hands):
            features[(held.take.name, side)] = methods.stream_features(
                held.sensor, side, HandFeatureSpec.from_dict(model.feature_spec))
    for settings, score in zip(runtime_grid, scores):
        tuned = with_transitions(model, settings)
        for held in helds:
            per_side = []
            for side in hand_sides(hands):
                estimator = tuned.estimator(side, **estimator_options(settings))
                outputs = [estimator.filter(h) for h in features[(held.take.name, side)]]
                fingers = np.array([out.fingers for out in outputs])
                weights = methods.output_class_weights(estimator, outputs, classes)
                per_side.append((side, fingers, weights))
            protocol.score_take(score, held, per_side, rest_wrist)
    return scores


class GridTuner:
    """
    Inner cross-validation over training and runtime settings.

    Parameters
    ----------
    training_grid
        list of TrainingParams override dicts (each needs new models).
    runtime_grid
        list of runtime setting dicts (estimator options, transitions).
    inner_folds
        number of inner folds over the outer fold's training takes.
    inner_rounds
        how many of those folds are run (1: a single hold-out split of
        1/inner_folds of the training takes, the cheap default; inner_folds: full CV).
    rate_tolerance
        settings within this of the best inner rate compete on error.
    jerk_weight
        degrees of RMS error worth one decade of jerk ratio.
    sensor_seed
        base seed of the simulated sensor for the inner held-out takes.
    noise
        SensorNoise of the simulated sensor.
    progress
        callable(str) for progress lines, or None.

    """

    def __init__(self, training_grid, runtime_grid, inner_folds=3, inner_rounds=None,
                 rate_tolerance=0.0, jerk_weight=2.0, sensor_seed=1000, noise=None,
                 progress=None):
        """Store the grids and the choice rule."""
        self.training_grid = list(training_grid) or [{}]
        self.runtime_grid = list(runtime_grid) or [{}]
        self.inner_folds = inner_folds
        self.inner_rounds = inner_rounds
        self.rate_tolerance = rate_tolerance
        self.jerk_weight = jerk_weight
        self.sensor_seed = sensor_seed
        self.noise = noise
        self.progress = progress

    def __call__(self, takes, hands):
        """Return (training overrides, estimator settings, info) chosen on ``takes``."""
        classes = sorted({label for take in takes for label in take.labels if label})
        folds = take_folds.k_folds(len(takes), self.inner_folds, seed=len(takes))
        folds = folds[:self.inner_rounds] if self.inner_rounds else folds
        table = np.zeros((len(self.training_grid), len(self.runtime_grid), 3))
        totals = [[scoring.MethodScore(classes, 1 / 30) for _ in self.runtime_grid]
                  for _ in self.training_grid]
        for train_index, test_index in folds:
            inner_train = [takes[i] for i in train_index]
            inner_test = [takes[i] for i in test_index]
            for t, training in enumerate(self.training_grid):
                model = train_takes(inner_train, hands, methods.merged_params(training))
                scores = score_runtime_settings(model, inner_test, hands, classes,
                                                self.runtime_grid, self.sensor_seed,
                                                self.noise, base_index=min(test_index))
                for r, score in enumerate(scores):
                    _merge(totals[t][r], score)
        for t in range(len(self.training_grid)):
            for r in range(len(self.runtime_grid)):
                summary = totals[t][r].summary()
                table[t, r] = (summary['estimation_rate'] or 0.0,
                               summary['finger_rmse_deg'] or float('inf'),
                               summary['jerk_ratio'] or float('inf'))
        t, r = self.choose(table)
        info = {'inner_folds': len(folds), 'inner_rate': float(table[t, r, 0]),
                'inner_rmse_deg': float(table[t, r, 1]), 'inner_jerk_ratio': float(table[t, r, 2]),
                'candidates': int(table.shape[0] * table.shape[1])}
        if self.progress is not None:
            self.progress('tuning chose training %s, estimator %s (inner rate %.3f, rmse %.2f '
                          'deg, jerk %.3g)' % (_shown(self.training_grid[t]),
                                               _shown(self.runtime_grid[r]), *table[t, r]))
        return self.training_grid[t], self.runtime_grid[r], info

    def choose(self, table):
        """Return the (training, runtime) indices the fixed rule picks from (T, R, 3)."""
        rates = table[..., 0]
        best = rates.max()
        penalty = table[..., 1] + self.jerk_weight * np.abs(np.log10(
            np.clip(table[..., 2], 1e-12, None)))
        penalty = np.where(rates >= best - self.rate_tolerance - 1e-12, penalty, math.inf)
        flat = int(np.argmin(penalty))
        return np.unravel_index(flat, rates.shape)


def _shown(overrides):
    """Return overrides for the progress line: JSON, and ``(defaults)`` when there are none."""
    return json.dumps(overrides) + (' (defaults)' if not overrides else '')


def _merge(into, score):
    """Add one MethodScore's accumulated material to another (same classes)."""
    into.true_labels += score.true_labels
    into.estimated_labels += score.estimated_labels
    into.frame_errors += score.frame_errors
    into.jerk_estimated += score.jerk_estimated
    into.jerk_truth += score.jerk_truth
    into.per_take += score.per_take


# What the default tuner searches (kept small: every training setting costs one model per
# inner fold, every runtime setting one pass over the inner held-out takes): the shipped
# defaults (methods.OURS_TRAINING, OURS_ESTIMATOR) and their nearest alternatives, so that
# tuning can only move away from them where the inner folds say so. Training: class-pure
# sub-models or the clusters as found (split_labels). Runtime: equation 9 as a mixture over
# every active state or over the likeliest phase, with none, the learned share (the
# default) or most of the output from the ridge read-out (readout_blend 0, -1, 0.85; 0.85
# suits the real takes and costs the joerg corpus 1 degree, README). The per-state
# regression stays off (three times the jerk for no accuracy on the seed-7 and seed-8
# development corpora), and the smoothing and follower stay as shipped (the unsmoothed row
# shows what they do).
DEFAULT_TRAINING_GRID = [
    {},
    {'split_labels': False},
]
DEFAULT_RUNTIME_GRID = {'output': ['mixture', 'likeliest'],
                        'smoothing': [methods.OURS_ESTIMATOR['smoothing']],
                        'regression': [methods.OURS_ESTIMATOR['regression']],
                        'follow_time': [methods.OURS_ESTIMATOR['follow_time']],
                        'follow_feedforward': [methods.OURS_ESTIMATOR['follow_feedforward']],
                        'readout_blend': sorted({0.0, methods.OURS_ESTIMATOR['readout_blend'],
                                                 0.85})}


def default_tuner(inner_folds=3, inner_rounds=1, sensor_seed=1000, noise=None,
                  progress=None):
    """Return the :class:`GridTuner` ``evaluate --tune inner`` uses."""
    return GridTuner(DEFAULT_TRAINING_GRID, expand_grid(DEFAULT_RUNTIME_GRID), inner_folds,
                     inner_rounds, sensor_seed=sensor_seed, noise=noise, progress=progress)
