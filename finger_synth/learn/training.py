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

Defaults that depart from the paper (each a :class:`TrainingParams` field; ``PAPER_PARAMS``
restores the paper's choices): smoothed position features instead of velocities (sensor
jitter), the wrist trajectory beside the fingers in the clustering vectors, k raised to
explain 97 % of the variance, members' own fingers in the state statistics, and full hand
covariances with a relative floor of 1 in the HHMM. How each fares against the paper's
choices is measured by the ``evaluate`` command (README, "Evaluation and benchmarks").

Labels (read by :mod:`~finger_synth.learn.takes`): a segment is labelled with the class of
at least half its frames (else ''), a sub-model with the most common label among its members
('' when unlabelled members are the majority).
"""

import concurrent.futures
import dataclasses
import math
import multiprocessing
import numbers
import re
import time

from finger_synth.learn import clustering
from finger_synth.learn.features import (DEFAULT_GROUPS, DEFAULT_SMOOTHING, hand_features,
                                         HandFeatureSpec)
from finger_synth.learn.hhmm import HierarchicalHMM
from finger_synth.learn.model import FingerModel
from finger_synth.learn.ridge_readout import fit_ridge_readout
from finger_synth.learn.segmentation import (DEFAULT_MIN_LENGTH, DEFAULT_STATIC_THRESHOLD,
                                             Phase, segment)
from finger_synth.learn.takes import (data_fingerprint, load_takes, report_progress,
                                      TrainingDataError)
from finger_synth.learn.training_pool import phase_chains, submit, train_workers
from finger_synth.learn.wrist_signal import wrist_signal
from finger_synth.motion.finger_angles import joint_names
from finger_synth.motion.sides import hand_sides, SIDES
import numpy as np

# Full hand covariances and a generous relative floor: with the diagonal default and 0.02
# the estimator did no better than the mean pose on the default corpus's training takes; a
# floor of 1 (against 0.5) won the tuner's inner folds on the development corpora.
DEFAULT_HHMM = {'covariance_type': 'full', 'reg_rel': 1.0}
# The paper's method as written, for comparison (pass as ``params``): its h_t (directions
# and velocities, no smoothing), finger-only clustering with k at the elbow, one finger output
# per cluster, and the HHMM's own defaults.
PAPER_PARAMS = {'feature_groups': ('upper_arm', 'forearm', 'hand', 'shoulder_velocity',
                                   'elbow_velocity', 'wrist_velocity', 'delta_d', 'delta_v'),
                'feature_smoothing': 0.0, 'cluster_wrist_weight': 0.0, 'min_variance': 0.0,
                'max_clusters': 12, 'max_cluster_share': 1.0,
                'member_fingers': 'representative', 'hhmm': {}, 'readout_ridge': None}


class TrainingParamError(ValueError):
    """A bad training parameter; ``field`` names it, ``reason`` says what is wrong."""

    def __init__(self, field, reason):
        super().__init__(f'training parameter {field}: {reason}')
        self.field = field
        self.reason = reason


def _number(x):
    return isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(x)


def _integer(x):
    return _number(x) and int(x) == x


# (field, test, what it expects): TrainingParams.__post_init__ runs them in this order; a test
# that raises on a value of the wrong type counts as failed.
_PARAM_CHECKS = (
    ('fps', lambda x: _number(x) and x > 0, 'a finite number > 0, Hz'),
    ('scale', lambda x: x is None or (_number(x) and x > 0), 'null or a finite number > 0'),
    ('static_threshold', lambda x: _number(x) and x >= 0,
     'a finite number >= 0, arm lengths per second'),
    ('min_length', lambda x: _integer(x) and x >= 1, 'an integer >= 1, frames'),
    ('max_clusters', lambda x: _integer(x) and x >= 1, 'an integer >= 1'),
    ('cluster_length', lambda x: _integer(x) and x >= 2, 'an integer >= 2, frames'),
    ('fallback_variance', lambda x: _number(x) and 0 < x <= 1, 'a number in (0, 1]'),
    ('min_variance', lambda x: _number(x) and 0 <= x <= 1, 'a number in [0, 1]'),
    ('max_cluster_share', lambda x: _number(x) and 0 < x <= 1, 'a number in (0, 1]'),
    ('cluster_wrist_weight', lambda x: _number(x) and x >= 0, 'a finite number >= 0'),
    ('member_fingers', lambda x: x in ('own', 'representative'), "'own' or 'representative'"),
    ('split_labels', lambda x: isinstance(x, bool), 'true or false'),
    ('hhmm', lambda x: isinstance(x, dict) and 'n_hand_features' not in x,
     'an object of HierarchicalHMM options, without n_hand_features'),
    ('feature_groups', lambda x: not isinstance(x, str) and tuple(x) is not None,
     'a list of feature group names'),
    ('readout_ridge', lambda x: x is None or (_number(x) and x >= 0),
     'null or a finite number >= 0'),
)
# HandFeatureSpec field -> the TrainingParams field that sets it.
_SPEC_FIELDS = {'groups': 'feature_groups', 'weights': 'feature_weights',
                'root_lateral': 'root_lateral', 'smoothing': 'feature_smoothing',
                'rate': 'fps'}


@dataclasses.dataclass
class TrainingParams:
    """
    Every choice the offline pipeline makes, stored in the model file.

    Attributes
    ----------
    fps : float
        Sensor rate the takes are resampled to, Hz.
    scale : float or None
        Multiplies BVH positions into metres; None: 1, or 0.01 when the rest-pose arm is
        longer than 2 m (a centimetre file).
    static_threshold : float
        Wrist speed under which a hand is static (phase P3), arm lengths per second.
    min_length : int
        Shortest segment, frames at ``fps``.
    d_prominence, v_prominence : float
        Smallest extremum of distance (arm lengths) and speed (arm lengths / s, None: the
        static threshold) that cuts a segment.
    max_clusters : int
        Largest k tried per phase.
    max_cluster_share : float
        Largest k as a share of the phase's segments, but at least 4 (the paper's table 1 has
        13-15 %); keeps a hand that hardly moves from getting a sub-model per jitter.
    cluster_length : int
        Frames of the aligned, resampled segment vectors k-means sees.
    fallback_variance : float
        Explained variance that picks k when the curve has no elbow.
    min_variance : float
        k is at least the smallest number of clusters explaining this share of the variance
        (0: the elbow alone, as the paper).
    cluster_wrist_weight : float
        Weight of the aligned wrist trajectory beside the fingers in the k-means vectors
        (0: the paper's finger-only clustering).
    member_fingers : str
        ``'own'`` (members' own aligned finger frames train a state) or ``'representative'``
        (the paper's single finger output per cluster).
    split_labels : bool
        Split every cluster into one sub-model per class label of its members, so that no
        sub-model mixes classes (:func:`~finger_synth.learn.training_pool.label_groups`;
        no effect on unlabelled takes).
    seed : int
        Seed of k-means.
    feature_groups : tuple[str, ...]
        Hand feature groups (see :mod:`finger_synth.learn.features`).
    feature_weights : dict[str, float]
        Weight per feature group.
    root_lateral : str
        ``'shoulders'`` or ``'hips'``: the root frame's lateral axis.
    feature_smoothing : float
        ``HandFeatureSpec.smoothing`` (causal smoothing before differencing, 0: off).
    hhmm : dict
        Keyword arguments of :class:`~finger_synth.learn.hhmm.HierarchicalHMM` (besides
        ``n_hand_features``), e.g. ``reg_abs``, ``reg_rel``, ``self_transition``.
    readout_ridge : float or None
        Also fit each hand's ridge read-out of the fingers on h_t (on the takes as the
        simulated Kinect records them) with this relative penalty (None: none), for
        ``FingerEstimator(readout_blend=...)``; see :mod:`~finger_synth.learn.ridge_readout`.
        The default 0.1 is what the node's default ``readout_blend`` reads out.

    """

    fps: float = 30.0
    scale: float = None
    static_threshold: float = DEFAULT_STATIC_THRESHOLD
    min_length: int = DEFAULT_MIN_LENGTH
    d_prominence: float = 0.02
    v_prominence: float = None
    max_clusters: int = 24
    max_cluster_share: float = 0.25
    cluster_length: int = 16
    fallback_variance: float = 0.8
    min_variance: float = 0.97
    cluster_wrist_weight: float = 6.0
    member_fingers: str = 'own'
    split_labels: bool = False
    seed: int = 0
    feature_groups: tuple = DEFAULT_GROUPS
    feature_weights: dict = dataclasses.field(default_factory=dict)
    root_lateral: str = 'shoulders'
    feature_smoothing: float = DEFAULT_SMOOTHING
    hhmm: dict = dataclasses.field(default_factory=lambda: dict(DEFAULT_HHMM))
    readout_ridge: float = 0.1

    def __post_init__(self):
        """Validate; TrainingParamError naming the bad field."""
        for name, ok, expected in _PARAM_CHECKS:
            try:
                good = bool(ok(getattr(self, name)))
            except (TypeError, ValueError):
                good = False
            if not good:
                raise TrainingParamError(name, f'bad value {getattr(self, name)!r} '
                                               f'(expected {expected})')
        self.feature_groups = tuple(self.feature_groups)
        # Builds the spec once so that bad feature settings fail here, not mid-training.
        try:
            self.feature_spec()
        except (TypeError, ValueError) as error:
            found = re.match(r'HandFeatureSpec\.(\w+)', str(error))
            field = _SPEC_FIELDS.get(found.group(1) if found else '', 'feature_groups')
            raise TrainingParamError(field, str(error)) from None

    def feature_spec(self, rest_wrist=None):
        """Return the HandFeatureSpec these parameters ask for (optionally with rests)."""
        kwargs = {'groups': self.feature_groups, 'weights': self.feature_weights,
                  'root_lateral': self.root_lateral, 'rate': self.fps,
                  'smoothing': self.feature_smoothing}
        if rest_wrist is not None:
            kwargs['rest_wrist'] = rest_wrist
        return HandFeatureSpec(**kwargs)

    def segment(self, signal):
        """
        Cut one hand of a take into phases with these settings.

        Parameters
        ----------
        signal : WristSignal
            The hand's signals; the distance is taken from the take's own rest.

        Returns
        -------
        list[Segment]
            Tiling the take (:func:`~finger_synth.learn.segmentation.segment`).

        """
        return segment(signal.distance(), signal.speed, self.static_threshold,
                       self.min_length, self.d_prominence, self.v_prominence)

    def to_dict(self):
        """Return a JSON-able dict."""
        out = dataclasses.asdict(self)
        out['feature_groups'] = list(self.feature_groups)
        hhmm = dict(self.hhmm)
        if hhmm.get('phase_transitions') is not None:
            hhmm['phase_transitions'] = np.asarray(hhmm['phase_transitions']).tolist()
        out['hhmm'] = hhmm
        return out

    @classmethod
    def from_dict(cls, data):
        """Build from a dict (unknown keys and bad values refused with TrainingParamError)."""
        data = dict(data or {})
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise TrainingParamError(unknown[0], f'unknown training parameter; known: '
                                                 f'{", ".join(sorted(known))}')
        return cls(**data)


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
    features = [submit(executor, hand_features, take.skeleton, side, spec) for take in takes]
    for index, (take, signal) in enumerate(zip(takes, signals)):
        wrist = signal.wrist
        hands = features[index].result()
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
        for side in sides:
            models[side].set_readout(*fit_ridge_readout(takes, side, spec,
                                                        params.readout_ridge, params.seed))
    summary['seconds'] = round(time.perf_counter() - started, 3)
    if mapping is None:
        mapping = takes[0].mapping.to_dict() if takes[0].mapping is not None else {}
    metadata = {'summary': summary, 'takes': [t.name for t in takes],
                'classes': sorted({label for t in takes for label in t.labels if label})}
    return FingerModel(hands=models, feature_spec=spec.to_dict(), skeleton_mapping=mapping,
                       joint_names={side: joint_names(side) for side in sides},
                       training_params=params.to_dict(), fingerprint='', metadata=metadata)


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
