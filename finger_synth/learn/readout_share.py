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
The ridge read-out's share of the output, learned by cross-validation inside training.

Why (issue 10): the share ``b`` of :class:`~finger_synth.learn.ridge_readout.RidgeBlend` that
minimises the held-out finger error differs between kinds of data. On the labelled gesture
corpora the HHMM's state means are the better read-out (the best share was 0.15 to 0.4 for
the gesturing hand), on real conversational takes the ridge is (0.5 to 1). Every fixed
share lost on one or the other: 0.4 left both real takes worse than the mean pose, 0.85 lost
the joerg corpus to the nearest neighbour. So training measures it on its own takes, as the
evaluation measures the method: it holds out a part of them, trains an inner model on the
rest, records the held-out part with the simulated sensor, streams it through the estimator
with the shipped read-out (:data:`~finger_synth.learn.readout_defaults.READOUT`, share 0) and
through the ridge's own follower, and takes the share that minimises the squared error of
``(1 - b) hhmm + b ridge`` over every held-out frame (closed form, clipped to [0, 1]). The
output with share b is exactly that mixture, so no search is needed.

The folds are takes (:func:`~finger_synth.learn.take_folds.k_folds`) when there are at least as
many as folds, else consecutive blocks of each take with a guard
(:func:`~finger_synth.learn.take_folds.take_blocks`): one long real take is its own
performer. Above ``max_frames`` training frames, a seeded subset of the takes is used, so
that training at scale pays a bounded extra cost.
"""

import concurrent.futures
import multiprocessing

from finger_synth.learn.estimator_batch import filter_hands
from finger_synth.learn.features import hand_features_of, HandFeatureSpec
from finger_synth.learn.readout_defaults import READOUT
from finger_synth.learn.ridge_readout import mix_many, RIDGE_FOLLOW_TIME, RidgeBlend
from finger_synth.learn.take_folds import cut_take, k_folds, take_blocks
from finger_synth.learn.takes import report_progress
from finger_synth.sensor.simulator import SensorNoise, SimulatedSensor
import numpy as np

# The inner held-out takes are recorded with sensor seeds from here on (the ridge's own
# training recordings use the training seed and up).
SENSOR_SEED_OFFSET = 1000


def share_folds(takes, folds, seed=0, max_frames=None):
    """
    Return the pieces and folds of the inner cross-validation.

    Parameters
    ----------
    takes : list[finger_synth.learn.takes.Take]
        The training takes.
    folds : int
        Number of folds, at least 2.
    seed : int
        Seed of the fold shuffle and of the subset.
    max_frames : int or None
        Above this many frames, a seeded subset of the takes holding about this many (at most
        twice), a take longer than this cut to its first ``max_frames`` frames.

    Returns
    -------
    (pieces, folds) : the takes the folds index and a list of (train indices, held-out
        indices), or (pieces, []) when the takes are too few and too short to be split (one
        take shorter than ``folds`` blocks of more than two seconds).

    """
    if max_frames is not None and sum(len(t) for t in takes) > max_frames:
        order = np.random.default_rng(seed).permutation(len(takes))
        kept, total = [], 0
        for i in order:
            if total >= max_frames:
                break
            take = takes[i]
            if len(take) > max_frames:  # one long take: its first max_frames frames
                take = cut_take(take, 0, max_frames, take.name)
            kept.append(take)
            total += len(take)
        takes = kept
    if len(takes) >= folds:
        return takes, k_folds(len(takes), folds, seed)
    try:
        pieces, blocks, _ = take_blocks(takes, folds)
    except ValueError:
        return takes, []
    return pieces, blocks


def held_out_streams(model, takes, side, sensor_seeds, noise=None):
    """
    Stream held-out takes through the simulated sensor, the estimator and the ridge follower.

    The takes run in lockstep, frame t of every take still going through one
    :func:`~finger_synth.learn.estimator_batch.filter_hands` step (each take's own estimator,
    within 1e-12 of its own ``filter``), and the ridge followers through one
    :func:`~finger_synth.learn.ridge_readout.mix_many`.

    Parameters
    ----------
    model : finger_synth.learn.model.FingerModel
        An inner model, trained without ``takes``, with a ridge read-out.
    takes : list[finger_synth.learn.takes.Take]
        The held-out takes.
    side : str
        ``'left'`` or ``'right'``.
    sensor_seeds : list[int]
        Seed of each take's recording.
    noise : SensorNoise or None
        The sensor's degradations (default ``SensorNoise()``).

    Returns
    -------
    list of (hhmm, ridge, truth), one per take: each (T', F) radians on the delivered frames:
        the estimator's output with share 0, the ridge read-out through its follower (holding
        where the estimator holds), and the captured fingers.

    """
    spec = HandFeatureSpec.from_dict(model.feature_spec)
    hhmm = model.hands[side]
    sensors = [SimulatedSensor(SensorNoise() if noise is None else noise,
                               sensor_seed).apply(take.skeleton)
               for take, sensor_seed in zip(takes, sensor_seeds)]
    truths = [take.fingers[side][np.searchsorted(np.asarray(take.skeleton.times), sensor.times)]
              for take, sensor in zip(takes, sensors)]
    # The batch features are the streamed ones exactly (test_learn_features), at a tenth of
    # the cost.
    features = hand_features_of(sensors, side, spec)
    estimators = [model.estimator(side, **dict(READOUT, readout_blend=0.0)) for _ in takes]
    ridges = [RidgeBlend(hhmm.readout_gain_, hhmm.readout_offset_, 1.0, RIDGE_FOLLOW_TIME)
              for _ in takes]
    outputs = [np.empty_like(t) for t in truths]
    followed = [np.empty_like(t) for t in truths]
    for t in range(max((len(f) for f in features), default=0)):
        going = [k for k, f in enumerate(features) if t < len(f)]
        rows = np.array([features[k][t] for k in going])
        stepped = filter_hands([estimators[k] for k in going], rows)
        valid = [i for i, out in enumerate(stepped) if out.valid]
        fingers = np.array([out.fingers for out in stepped])
        if valid:
            mixed = mix_many([ridges[going[i]] for i in valid], rows[valid], fingers[valid])
            for i, row in zip(valid, mixed):
                followed[going[i]][t] = row
        for i, (k, out) in enumerate(zip(going, stepped)):
            outputs[k][t] = fingers[i]
            if not out.valid:
                followed[k][t] = ridges[k].hold(fingers[i])
    return list(zip(outputs, followed, truths))


def best_share(hhmm, ridge, truth):
    """
    Return the share b in [0, 1] minimising the squared error of ``(1 - b) hhmm + b ridge``.

    Parameters
    ----------
    hhmm, ridge, truth : np.ndarray, shape (N, F)
        Radians; rows with a non-finite value are left out.

    Returns
    -------
    float, or None when no row is left or the two read-outs never differ.

    """
    finite = np.all(np.isfinite(hhmm) & np.isfinite(ridge) & np.isfinite(truth), axis=1)
    apart = (ridge - hhmm)[finite]
    error = (truth - hhmm)[finite]
    spread = float(np.sum(apart * apart))
    if spread <= 0.0:
        return None
    return float(np.clip(np.sum(apart * error) / spread, 0.0, 1.0))


def fold_streams(train, train_takes, held_takes, held_index, sides, seed=0):
    """
    Train one inner fold and stream its held-out takes (a pool task).

    Parameters
    ----------
    train : callable
        As :func:`fit_readout_share`.
    train_takes, held_takes : list[finger_synth.learn.takes.Take]
        The fold's training and held-out takes.
    held_index : list[int]
        The held-out takes' indices among the pieces (their sensor seeds).
    sides : sequence of str
        The hands.
    seed : int
        Base seed, as :func:`fit_readout_share`.

    Returns
    -------
    dict side -> list of (hhmm, ridge, truth), one per held-out take, as
    :func:`held_out_streams`.

    """
    model = train(train_takes)
    seeds = [seed + SENSOR_SEED_OFFSET + i for i in held_index]
    return {side: held_out_streams(model, held_takes, side, seeds) for side in sides}


def fit_readout_share(takes, sides, train, folds=3, seed=0, max_frames=None, progress=False,
                      workers=1):
    """
    Learn each hand's ridge share by cross-validation on the training takes.

    Parameters
    ----------
    takes : list[finger_synth.learn.takes.Take]
        The training takes.
    sides : sequence of str
        The hands.
    train : callable
        ``train(takes) -> FingerModel`` with a ridge read-out (training's own settings, without
        this cross-validation); picklable when ``workers`` > 1.
    folds, seed, max_frames
        As :func:`share_folds`.
    progress : bool
        Report each fold on stderr.
    workers : int
        Processes that run the folds (spawned; 1: in this process). The shares are the same
        for any number: the folds' streams are gathered in fold order.

    Returns
    -------
    dict side -> float or None: None when the takes could not be split or held nothing.

    """
    pieces, splits = share_folds(takes, folds, seed, max_frames)
    jobs = [([pieces[i] for i in train_index], [pieces[i] for i in test_index], test_index)
            for train_index, test_index in splits]
    streams = {side: [] for side in sides}
    workers = min(workers, len(jobs)) if len(jobs) > 1 else 1
    report_progress(progress, f'ridge share: cross-validation over {len(jobs)} inner folds '
                              f'({workers} process{"es" if workers > 1 else ""})' if jobs else
                    f'ridge share: the takes do not split into {folds} folds; none learned')

    def gather(n, result):
        for side in sides:
            streams[side].extend(result[side])
        report_progress(progress, f'ridge share: fold {n + 1}/{len(jobs)} done')

    if workers > 1:
        with concurrent.futures.ProcessPoolExecutor(
                workers, mp_context=multiprocessing.get_context('spawn')) as pool:
            futures = [pool.submit(fold_streams, train, *job, sides, seed) for job in jobs]
            for n, future in enumerate(futures):
                gather(n, future.result())
    else:
        for n, job in enumerate(jobs):
            gather(n, fold_streams(train, *job, sides, seed))
    return {side: best_share(*(np.concatenate([part[k] for part in parts]) for k in range(3)))
            if parts else None for side, parts in streams.items()}
