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
Training settings: :class:`TrainingParams`, its checks, and the paper's choices.

Defaults that depart from the paper (each a :class:`TrainingParams` field; ``PAPER_PARAMS``
restores the paper's choices): smoothed position features instead of velocities (sensor
jitter), the wrist trajectory beside the fingers in the clustering vectors, k raised to
explain 97 % of the variance, members' own fingers in the state statistics, and full hand
covariances with a relative floor of 1 in the HHMM; also a ridge read-out of the fingers on
h_t for the estimator to blend in (``readout_ridge``). How each fares against the paper's
choices is measured by the ``evaluate`` command (README, "Evaluation and benchmarks").
"""

import dataclasses
import math
import numbers
import re

from finger_synth.learn.features import DEFAULT_GROUPS, DEFAULT_SMOOTHING, HandFeatureSpec
from finger_synth.learn.segmentation import (DEFAULT_MIN_LENGTH, DEFAULT_STATIC_THRESHOLD,
                                             segment)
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
                'member_fingers': 'representative', 'split_labels': False, 'hhmm': {},
                'readout_ridge': None, 'readout_share_folds': 0}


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
    ('readout_share_folds', lambda x: _integer(x) and (x == 0 or x >= 2),
     'an integer: 0 (no share learned) or >= 2 folds'),
    ('readout_share_frames', lambda x: _integer(x) and x >= 1, 'an integer >= 1, frames'),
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
        no effect on unlabelled takes). On by default: the solo style's classes share wrist
        paths and hand shapes, and merged sub-models voted for the majority class.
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
    readout_share_folds : int
        Learn each hand's share of that read-out in the output by this many folds of
        cross-validation on the training takes (:mod:`~finger_synth.learn.readout_share`;
        0: none, the estimator then blends the fixed share shipped before). Costs about one
        more training on the takes (at most ``readout_share_frames`` of them).
    readout_share_frames : int
        Above this many training frames the share is learned on a seeded subset of whole
        takes holding about this many (10 minutes at 30 Hz by default; the share is one number
        per hand), which bounds its cost.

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
    split_labels: bool = True
    seed: int = 0
    feature_groups: tuple = DEFAULT_GROUPS
    feature_weights: dict = dataclasses.field(default_factory=dict)
    root_lateral: str = 'shoulders'
    feature_smoothing: float = DEFAULT_SMOOTHING
    hhmm: dict = dataclasses.field(default_factory=lambda: dict(DEFAULT_HHMM))
    readout_ridge: float = 0.1
    readout_share_folds: int = 3
    readout_share_frames: int = 18000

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
