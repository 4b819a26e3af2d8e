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
The offline pipeline: mocap takes in, a FingerModel out (paper sections 3 and 4.2).

Takes come from :mod:`finger_synth.learn.takes` (:class:`~finger_synth.learn.takes.Take`,
:func:`~finger_synth.learn.takes.load_takes`; evaluation loads them there too).

Per hand, from the takes: the wrist trajectory relative to the shoulder, its rest position
(median over the take's slowest 10 % of frames), distance ``d`` and speed ``v``, the phases
(:mod:`~finger_synth.learn.segmentation`); the hand features with the spec's rest position
set to the mean of the takes' rests (:mod:`~finger_synth.learn.features`); per phase the
clusters, their representatives and the DTW-aligned samples of their members
(:mod:`~finger_synth.learn.clustering`); one :class:`~finger_synth.learn.hhmm.StateChain` per
cluster and a fitted :class:`~finger_synth.learn.hhmm.HierarchicalHMM`.

Its settings are :class:`~finger_synth.learn.training_params.TrainingParams`.

Labels (read by :mod:`~finger_synth.learn.takes`): a segment is labelled with the class of
at least half its frames (else ''), a sub-model with the most common label among its members
('' when unlabelled members are the majority).
"""

import concurrent.futures
import dataclasses
import functools
import multiprocessing
import time

from finger_synth.learn import clustering
from finger_synth.learn.features import hand_features, hand_features_of
from finger_synth.learn.hhmm import HierarchicalHMM
from finger_synth.learn.model import FingerModel
from finger_synth.learn.readout_share import fit_readout_share
from finger_synth.learn.ridge_readout import fit_ridge_readout
from finger_synth.learn.segmentation import Phase
from finger_synth.learn.takes import (data_fingerprint, load_takes, report_progress,
                                      TrainingDataError)
from finger_synth.learn.training_params import TrainingParams
from finger_synth.learn.training_pool import phase_chains, submit, train_workers
from finger_synth.learn.wrist_signal import wrist_signal
from finger_synth.motion.finger_angles import joint_names
from finger_synth.motion.sides import hand_sides, SIDES
import numpy as np


# The ridge share's cross-validation (three inner trainings on two thirds of the takes, and
# the estimator over all of them) costs about this many trainings of the takes.
SHARE_COST = 4


@dataclasses.dataclass
class _SegmentData:
    take: int
    start: int
    end: int
    phase: int
    label: str
    wrist: np.ndarray
    hand: np.ndarray
    fingers: np.ndarray


def _segment_label(labels):
    named = [x for x in labels if x]
    if 2 * len(named) < len(labels):
        return ''
    return clustering.majority_label(named)


def fitted_spec(takes, params, sides=SIDES):
    """
    Return the feature spec training builds from takes, and the takes' segmentation signals.

    Parameters
    ----------
    takes : list[finger_synth.learn.takes.Take]
        The training takes.
    params : TrainingParams
        Feature settings.
    sides : tuple[str, ...]
        Hands whose rest is set (the others keep the default rest).

    Returns
    -------
    spec : HandFeatureSpec
        ``rest_wrist`` of each side: the mean of the takes' rests.
    signals : dict[str, list[WristSignal]]
        Per side, one signal per take.

    """
    base = params.feature_spec()
    rests = dict(base.rest_wrist)
    signals = {}
    for side in sides:
        signals[side] = [wrist_signal(take.skeleton, side, base) for take in takes]
        rests[side] = [float(x) for x in np.mean([s.rest for s in signals[side]], axis=0)]
    return params.feature_spec(rests), signals


def train_hand(takes, side, spec, params, signals, progress=False, executor=None):
    """
    Train one hand's HierarchicalHMM.

    Parameters
    ----------
    takes : list[finger_synth.learn.takes.Take]
        Training takes.
    side : str
        ``'left'`` or ``'right'``.
    spec : HandFeatureSpec
        The final feature spec (its rest position set).
    params : TrainingParams
        Pipeline settings.
    signals : list[WristSignal]
        Per take, this hand's segmentation signals.
    progress : bool
        Report on stderr.
    executor : concurrent.futures.Executor, optional
        Computes the hand features (a task per take) and clusters the phases (a task per
        phase); None: in this thread.

    Returns
    -------
    (HierarchicalHMM, dict)
        The fitted model and its summary (segments, clusters per phase, states, ...).

    """
    records = []
    dropped = 0
    if executor is None:
        # In this thread all takes go side by side (the same rows as one at a time).
        features = hand_features_of([take.skeleton for take in takes], side, spec)
    else:
        features = [job.result() for job in [executor.submit(hand_features, take.skeleton,
                                                             side, spec) for take in takes]]
    for index, (take, signal) in enumerate(zip(takes, signals)):
        wrist = signal.wrist
        hands = features[index]
        fingers = take.fingers[side]
        for seg in params.segment(signal):
            hand = hands[seg.start:seg.end]
            if not np.all(np.isfinite(hand)):
                dropped += 1
                continue
            records.append(_SegmentData(index, seg.start, seg.end, int(seg.phase),
                                        _segment_label(take.labels[seg.start:seg.end]),
                                        wrist[seg.start:seg.end], hand,
                                        fingers[seg.start:seg.end]))
    if not records:
        raise TrainingDataError(f'{side} hand: no usable segment in the training takes')
    chains = []
    per_phase = []
    groups = [[r for r in records if r.phase == int(phase)] for phase in Phase]
    jobs = [submit(executor, phase_chains, int(phase), [r.wrist for r in group],
                   [r.fingers for r in group], [r.hand for r in group],
                   [r.label for r in group], params) for phase, group in zip(Phase, groups)]
    for phase, group, job in zip(Phase, groups, jobs):
        found = job.result()
        chains.extend(found)
        per_phase.append({'phase': phase.name, 'segments': len(group),
                          'clusters': len(found)})
        report_progress(progress, f'{side} {phase.name}: {len(group)} segments -> '
                                  f'{len(found)} clusters')
    hhmm = HierarchicalHMM(spec.n_features, **params.hhmm).fit(chains)
    summary = {
        'phases': per_phase,
        'segments': len(records),
        'clusters': len(chains),
        'states': int(hhmm.n_states_),
        'dropped_segments': dropped,
        'frames': int(sum(len(t) for t in takes)),
        'labels': sorted({c.label for c in chains if c.label}),
    }
    return hhmm, summary


def train_takes(takes, hands='both', params=None, progress=False, mapping=None,
                workers=1):
    """
    Train a FingerModel from loaded takes (evaluation calls this once per fold).

    Parameters
    ----------
    takes : list[finger_synth.learn.takes.Take]
        From :func:`load_takes`.
    hands : str
        ``'left'``, ``'right'`` or ``'both'``.
    params : TrainingParams or dict, optional
        Pipeline settings (defaults when None).
    progress : bool
        Report on stderr.
    mapping : dict, optional
        Skeleton mapping to record (default: the first take's).
    workers : int or None
        Processes that cluster the phases of both hands (None: :func:`train_workers`
        decides). The model is the same for any number. Above 1 the workers are spawned,
        so a script calling this needs the ``if __name__ == '__main__':`` guard.

    Returns
    -------
    FingerModel
        ``metadata['summary']`` holds the table-1 figures per hand, the training time and
        the workers used.

    """
    started = time.perf_counter()
    sides = hand_sides(hands)
    if isinstance(params, dict) or params is None:
        params = TrainingParams.from_dict(params)
    if not takes:
        raise TrainingDataError('no training takes')
    spec, signals = fitted_spec(takes, params, sides)
    models = {}
    summary = {'takes': len(takes), 'frames': int(sum(len(t) for t in takes)), 'hands': {}}
    asked_workers = workers
    workers = train_workers(workers, summary['frames'])
    summary['workers'] = workers
    if workers == 1:
        for side in sides:
            models[side], summary['hands'][side] = train_hand(takes, side, spec, params,
                                                              signals[side], progress)
    else:
        # Processes compute features and cluster phases; one thread per hand feeds them, so
        # that one hand's segmentation overlaps the other's work. Spawned, not forked: the
        # caller may hold threads (ROS, BLAS) that a fork would copy mid-operation.
        with concurrent.futures.ProcessPoolExecutor(
                workers, mp_context=multiprocessing.get_context('spawn')) as pool, \
                concurrent.futures.ThreadPoolExecutor(len(sides)) as threads:
            hands_done = {side: threads.submit(train_hand, takes, side, spec, params,
                                               signals[side], progress, pool)
                          for side in sides}
            for side in sides:
                models[side], summary['hands'][side] = hands_done[side].result()
    if params.readout_ridge is not None:
        readouts = fit_ridge_readout(takes, sides, spec, params.readout_ridge, params.seed)
        shares = _readout_shares(takes, hands, params, progress, asked_workers,
                                 summary['frames'])
        summary['readout_share'] = shares
        for side in sides:
            models[side].set_readout(*readouts[side], shares.get(side))
    summary['seconds'] = round(time.perf_counter() - started, 3)
    if mapping is None:
        mapping = takes[0].mapping.to_dict() if takes[0].mapping is not None else {}
    metadata = {'summary': summary, 'takes': [t.name for t in takes],
                'classes': sorted({label for t in takes for label in t.labels if label})}
    return FingerModel(hands=models, feature_spec=spec.to_dict(), skeleton_mapping=mapping,
                       joint_names={side: joint_names(side) for side in sides},
                       training_params=params.to_dict(), fingerprint='', metadata=metadata)


def _readout_shares(takes, hands, params, progress, workers, n_frames):
    """Each hand's learned ridge share (:mod:`~finger_synth.learn.readout_share`), or {}."""
    if not params.readout_share_folds:
        return {}
    inner = dataclasses.replace(params, readout_share_folds=0)
    # The cross-validation costs about four trainings of the takes, so a pool of processes
    # pays off on a smaller corpus than training's own.
    workers = train_workers(workers, SHARE_COST * n_frames)
    return fit_readout_share(takes, hand_sides(hands),
                             functools.partial(train_takes, hands=hands, params=inner),
                             params.readout_share_folds, params.seed,
                             params.readout_share_frames, progress, workers)


def train(data_dirs, skeleton=None, hands='both', params=None, progress=True, workers=1):
    """
    Train a FingerModel from directories of BVH takes.

    Parameters
    ----------
    data_dirs : str, Path or list of them
        Directories of BVH takes (with optional labels.csv) or .bvh files.
    skeleton : None, str or dict
        Joint mapping: None detects a preset; a preset name or a YAML path.
    hands : str
        ``'left'``, ``'right'`` or ``'both'``.
    params : TrainingParams or dict, optional
        Pipeline settings.
    progress : bool
        Report progress on stderr.
    workers : int or None
        See :func:`train_takes`.

    Returns
    -------
    FingerModel

    Raises
    ------
    TrainingDataError
        Bad or missing input, naming the file (and line) at fault.

    """
    started = time.perf_counter()
    if isinstance(params, dict) or params is None:
        params = TrainingParams.from_dict(params)
    takes = load_takes(data_dirs, skeleton, params.fps, params.scale, progress)
    loaded = time.perf_counter()
    model = train_takes(takes, hands, params, progress, workers=workers)
    model.fingerprint = data_fingerprint(data_dirs)
    summary = model.metadata['summary']
    summary['load_seconds'] = round(loaded - started, 3)
    summary['train_seconds'] = summary['seconds']
    summary['seconds'] = round(time.perf_counter() - started, 3)
    return model
