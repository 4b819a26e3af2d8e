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
Hand features h_t from a sensor-layout skeleton, batch (paper section 3.4).

The one function that makes training and runtime agree: both compute ``h_t`` here, from a
Kinect v2 layout skeleton (training projects mocap onto it first, runtime receives it from the
bridge). Only joint *positions* are used, so a source without joint orientations works too.

Root frame. Every vector is expressed in a body frame built from positions alone: origin at
SpineBase, ``z`` up along SpineBase -> SpineShoulder, ``y`` to the body's left (ShoulderRight
-> ShoulderLeft, or HipRight -> HipLeft with ``root_lateral='hips'``, made orthogonal to
``z``), ``x = y cross z`` forward. Shoulders are the default because legs are optional in
the projection (and often untracked by a seated or close sensor). Features are therefore
independent of where the body stands and which way it faces, and of the sensor's coordinate
convention.

Body size. Positions and velocities are divided by the arm length (shoulder -> elbow ->
wrist), measured on the skeleton itself as the running mean over the valid frames seen since
the last reset, so a tall and a short performer give comparable numbers without calibration.

Mirroring. With ``mirror_left=True`` (default) the left hand's vectors have their lateral
(``y``) component negated, so a left-arm feature means the same thing as the right-arm one
(negative ``y`` = away from the body, for either arm). Each hand still gets its own model.

The feature groups (a spec lists the ones it uses, in its order; ``DEFAULT_GROUPS`` are the
direction groups with ``thumb``, then ``wrist_position``, ``distance``, ``delta_d``,
``delta_v``; ``PAPER_GROUPS`` the paper's h_t, directions and velocities;
names for each column from :meth:`HandFeatureSpec.names`):

======================  ===  ==============================================================
group                   dim  meaning (root frame; lengths in arm lengths, time in seconds)
======================  ===  ==============================================================
``upper_arm``           3    unit direction shoulder -> elbow ("shoulder orientation")
``forearm``             3    unit direction elbow -> wrist ("elbow orientation")
``hand``                3    unit direction wrist -> hand ("wrist orientation")
``thumb``               3    unit direction wrist -> thumb (the wrist's twist)
``wrist_angles``        3    unit direction elbow -> wrist in the hand's own frame (x wrist
                             -> hand, y wrist -> thumb made orthogonal to x, z = x cross y):
                             the wrist's flexion and deviation, whatever the arm does
``shoulder_velocity``   3    velocity of the shoulder relative to the root, arm lengths / s
``elbow_velocity``      3    velocity of the elbow relative to the root, arm lengths / s
``wrist_velocity``      3    velocity of the wrist relative to the root, arm lengths / s
``delta_d``             1    rate of change of the wrist distance from rest, arm lengths / s
``delta_v``             1    rate of change of the wrist speed, arm lengths / s^2
``wrist_position``      3    wrist relative to the shoulder, arm lengths
``distance``            1    wrist distance from the rest position, arm lengths
======================  ===  ==============================================================

Bone directions are the continuous representation of the swing of each joint's orientation
(no wrap-around, no quaternion sign ambiguity) and survive Kinect's unreliable joint
orientations. ``delta_d`` and ``delta_v`` use the wrist relative to the shoulder, and the rest
position ``rest_wrist`` stored in the spec (training sets it from the takes' quietest frames,
see :func:`estimate_rest`), so runtime needs no calibration step. Both are divided by the
frame interval so that a dropped frame does not change their scale.

Each group is multiplied by its weight (``weights``, default 1); with full-covariance
Gaussians a weight acts against the absolute regularisation, i.e. it says how much a group is
trusted.

Temporal rules, identical in batch and streaming: velocities are backward differences to the
last valid frame divided by the true time step; when there is no previous valid frame, or it
is older than ``max_gap`` seconds, or time did not advance, the history restarts (velocities
and deltas are 0 for that frame; ``delta_v`` also 0 on the next). A frame where a needed joint
is not tracked (or inferred, with ``accept_inferred=False``) or non-finite gives a NaN row
and leaves the history untouched. With ``smoothing > 0`` the joint positions behind the
velocities, ``wrist_position``, ``distance`` and ``delta_d`` (and the speed behind
``delta_v``) are exponentially smoothed, causally, restarting with the history.
"""

import dataclasses

from finger_synth.learn.feature_history import FeatureHistory, step_histories
from finger_synth.motion.sides import check_side, SIDES
from finger_synth.sensor import kinect
import numpy as np

GROUP_SIZES = {
    'upper_arm': 3,
    'forearm': 3,
    'hand': 3,
    'thumb': 3,
    'shoulder_velocity': 3,
    'elbow_velocity': 3,
    'wrist_velocity': 3,
    'delta_d': 1,
    'delta_v': 1,
    'wrist_position': 3,
    'distance': 1,
    'wrist_angles': 3,
}
# Groups that need the Thumb joint (the hand's twist).
_THUMB_GROUPS = frozenset(('thumb', 'wrist_angles'))

# Positions rather than velocities by default: under the simulated sensor's 5 mm jitter the
# velocity groups made the estimate worse than the mean pose, the smoothed positions did not
# (README, "Evaluation and benchmarks": the paper's method as written). The wrist's own
# smoothed velocity helped on both real takes and the default corpus but cost the solo corpus
# 6.0 to 6.8 degrees (README, "Tried on real captures"), so it stays out.
PAPER_GROUPS = ('upper_arm', 'forearm', 'hand', 'shoulder_velocity', 'elbow_velocity',
                'wrist_velocity', 'delta_d', 'delta_v')
DEFAULT_GROUPS = ('upper_arm', 'forearm', 'hand', 'thumb', 'wrist_position', 'distance',
                  'delta_d', 'delta_v')
DEFAULT_SMOOTHING = 0.6

_ARM_JOINTS = {side: tuple(kinect.side_joint(name, side)
                           for name in ('Shoulder', 'Elbow', 'Wrist', 'Hand', 'Thumb'))
               for side in SIDES}
_ROLL1 = np.array([1, 2, 0])
_ROLL2 = np.array([2, 0, 1])
# Factors of the root-frame vectors of a mirrored (left) hand.
MIRROR = np.array([1.0, -1.0, 1.0])
_SPINE_BASE = kinect.JOINT_INDEX['SpineBase']
_SPINE_SHOULDER = kinect.JOINT_INDEX['SpineShoulder']
_LATERAL = {
    'hips': (kinect.JOINT_INDEX['HipLeft'], kinect.JOINT_INDEX['HipRight']),
    'shoulders': (kinect.JOINT_INDEX['ShoulderLeft'], kinect.JOINT_INDEX['ShoulderRight']),
}


@dataclasses.dataclass
class HandFeatureSpec:
    """
    What goes into h_t and how; stored in the model so runtime computes the same features.

    Attributes
    ----------
    groups : tuple[str, ...]
        Feature groups in column order (see the module docstring for the list).
    weights : dict[str, float]
        Multiplier per group (missing groups: 1.0).
    rest_wrist : dict[str, list[float]]
        Per side, the wrist rest position relative to the shoulder in the (mirrored) root
        frame, arm lengths, shape (3,). Default: arm hanging straight down.
    root_lateral : str
        ``'shoulders'`` or ``'hips'``: the joint pair giving the root frame's left axis.
    mirror_left : bool
        Negate the lateral component of the left hand's vectors.
    accept_inferred : bool
        Use joints the sensor reports as INFERRED (else they count as missing).
    max_gap : float
        Seconds after which the velocity history restarts.
    smoothing : float
        Causal exponential smoothing of the joint positions (and the wrist speed) before
        they are differenced, in [0, 1): the weight of the previous smoothed value (0: off,
        default 0.6).
        Sensor jitter is amplified by each difference (``delta_v`` is a second one); a
        value ``a`` delays by about ``a / (1 - a)`` frames.
    rate : float
        Nominal sensor rate, Hz (documentation of the training rate; the true time steps are
        used for differences).

    """

    groups: tuple = DEFAULT_GROUPS
    weights: dict = dataclasses.field(default_factory=dict)
    rest_wrist: dict = dataclasses.field(
        default_factory=lambda: {side: [0.0, 0.0, -1.0] for side in SIDES})
    root_lateral: str = 'shoulders'
    mirror_left: bool = True
    accept_inferred: bool = True
    max_gap: float = 0.25
    smoothing: float = DEFAULT_SMOOTHING
    rate: float = 30.0

    def __post_init__(self):
        """Validate the fields; raise ValueError naming the bad one."""
        self.groups = tuple(self.groups)
        unknown = [g for g in self.groups if g not in GROUP_SIZES]
        if unknown or not self.groups or len(set(self.groups)) != len(self.groups):
            raise ValueError(f'HandFeatureSpec.groups: unknown, empty or repeated groups '
                             f'{list(self.groups)!r}; known: {sorted(GROUP_SIZES)}')
        self.weights = {str(k): float(v) for k, v in dict(self.weights).items()}
        bad = [k for k, v in self.weights.items()
               if k not in GROUP_SIZES or not np.isfinite(v) or v < 0]
        if bad:
            raise ValueError(f'HandFeatureSpec.weights: bad entries {bad!r} (known groups, '
                             f'finite, >= 0)')
        rest = {}
        for side in SIDES:
            value = np.asarray(dict(self.rest_wrist).get(side, [0.0, 0.0, -1.0]), float)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise ValueError(f'HandFeatureSpec.rest_wrist[{side!r}]: expected 3 finite '
                                 f'numbers, got shape {value.shape}')
            rest[side] = [float(x) for x in value]
        self.rest_wrist = rest
        if self.root_lateral not in _LATERAL:
            raise ValueError(f'HandFeatureSpec.root_lateral: expected one of '
                             f'{sorted(_LATERAL)}, got {self.root_lateral!r}')
        if not (np.isfinite(self.max_gap) and self.max_gap > 0):
            raise ValueError(f'HandFeatureSpec.max_gap: expected > 0 s, got {self.max_gap!r}')
        if not (np.isfinite(self.smoothing) and 0 <= self.smoothing < 1):
            raise ValueError(f'HandFeatureSpec.smoothing: expected 0 <= smoothing < 1, got '
                             f'{self.smoothing!r}')
        if not (np.isfinite(self.rate) and self.rate > 0):
            raise ValueError(f'HandFeatureSpec.rate: expected > 0 Hz, got {self.rate!r}')

    def joint_indices(self, side):
        """
        Return the Kinect joint indices the features of one hand are computed from.

        Order: SpineBase, SpineShoulder, the lateral pair of ``root_lateral``, then the arm's
        shoulder, elbow, wrist, hand (and thumb when the ``thumb`` group is used); a frame
        lacking any of them gives a NaN row. With ``root_lateral`` ``shoulders`` the arm's
        shoulder appears twice (it is also one of the lateral pair).
        """
        check_side(side)
        needed = [_SPINE_BASE, _SPINE_SHOULDER, *_LATERAL[self.root_lateral],
                  *_ARM_JOINTS[side][:4]]
        if _THUMB_GROUPS.intersection(self.groups):
            needed.append(_ARM_JOINTS[side][4])
        return tuple(needed)

    def required_joints(self, sides=SIDES):
        """
        Return the Kinect joint names the features of ``sides`` need, in SDK order.

        The runtime gathers these before it computes a frame (names as in
        :data:`finger_synth.sensor.kinect.JOINTS`; ``kinect.SNAKE_NAMES`` at the same index
        gives the TF name).
        """
        indices = set()
        for side in ((sides,) if isinstance(sides, str) else sides):
            indices.update(self.joint_indices(side))
        return tuple(kinect.JOINTS[i] for i in sorted(indices))

    @property
    def n_features(self):
        """Return the number of columns of h_t."""
        return sum(GROUP_SIZES[g] for g in self.groups)

    def names(self):
        """Return one name per column of h_t, e.g. ``'forearm.x'``, ``'delta_d'``."""
        out = []
        for group in self.groups:
            if GROUP_SIZES[group] == 1:
                out.append(group)
            else:
                out.extend(f'{group}.{axis}' for axis in 'xyz')
        return out

    def weight_vector(self):
        """Return the per-column weights, shape (n_features,)."""
        return np.concatenate([np.full(GROUP_SIZES[g], self.weights.get(g, 1.0))
                               for g in self.groups])

    def to_dict(self):
        """Return a JSON-able dict that :meth:`from_dict` turns back into an equal spec."""
        out = dataclasses.asdict(self)
        out['groups'] = list(self.groups)
        return out

    @classmethod
    def from_dict(cls, data):
        """Build a spec from :meth:`to_dict` output; ValueError on unknown or bad fields."""
        if not isinstance(data, dict):
            raise ValueError(f'HandFeatureSpec: expected a dict, got {type(data).__name__}')
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f'HandFeatureSpec: unknown fields {unknown}')
        return cls(**data)


def _normalise(v):
    """Return unit vectors along the last axis (zero-length vectors give NaN)."""
    norm = np.sqrt((v * v).sum(axis=-1, keepdims=True))
    with np.errstate(invalid='ignore', divide='ignore'):
        return v / norm


def _to_frame(axes, v):
    """Express world vectors v (N, M, 3) in the frames whose world axes are axes (N, 3, 3)."""
    # Elementwise products summed over the last axis, not matmul: the same arithmetic for one
    # frame and for many, so the streaming and batch results are bit-identical. All M vectors
    # in one product: per-frame cost is in the number of numpy calls, not in their size.
    return (axes[:, None, :, :] * v[:, :, None, :]).sum(axis=-1)


def _cross(a, b):
    """np.cross of (N, 3) arrays, the same products and differences without its overhead."""
    return a[:, _ROLL1] * b[:, _ROLL2] - a[:, _ROLL2] * b[:, _ROLL1]


def arm_geometry(positions, tracking, side, spec):
    """
    Return the per-frame, history-free part of the features.

    The segmentation signal (:mod:`~finger_synth.learn.wrist_signal`) is built on it too.

    Parameters
    ----------
    positions : np.ndarray, shape (N, 25, 3)
        Kinect joint positions, metres (any fixed world frame).
    tracking : np.ndarray, shape (N, 25)
        Tracking states.
    side : str
        ``'left'`` or ``'right'``.
    spec : HandFeatureSpec
        Root frame, mirroring and tracking rules.

    Returns
    -------
    dict of arrays: ``valid`` (N,) bool, ``joints`` (N, 3, 3) shoulder/elbow/wrist relative
    to the root in the root frame (metres, mirrored), ``directions`` (N, 3 or 4, 3) upper
    arm, forearm, hand (and thumb) unit vectors, ``arm_length`` (N,) metres.

    """
    needed = list(spec.joint_indices(side))
    mirror = MIRROR if side == 'left' and spec.mirror_left else None
    return rows_geometry(positions[:, needed, :], tracking[:, needed], mirror, spec)


def rows_geometry(p, states, mirror, spec):
    """
    Return arm_geometry of gathered rows: p (N, J, 3), states (N, J) in joint_indices order.

    ``mirror`` None, or (3,) or (N, 1, 3) factors of the root-frame vectors (ones for rows
    not mirrored: a product by 1.0 is exact, so a row's numbers do not depend on the others).
    """
    lowest = kinect.TrackingState.INFERRED if spec.accept_inferred \
        else kinect.TrackingState.TRACKED
    valid = np.all(states >= lowest, axis=1) & np.all(np.isfinite(p), axis=(1, 2))

    up = _normalise(p[:, 1] - p[:, 0])
    lateral = p[:, 2] - p[:, 3]
    lateral = _normalise(lateral - (lateral * up).sum(axis=-1, keepdims=True) * up)
    forward = _cross(lateral, up)
    axes = np.stack([forward, lateral, up], axis=1)

    rel = _to_frame(axes, p[:, 4:] - p[:, :1])
    if mirror is not None:
        rel = rel * mirror
    # upper arm, forearm, hand (and wrist -> thumb)
    bones = rel[:, 1:4] - rel[:, 0:3]
    if _THUMB_GROUPS.intersection(spec.groups):
        bones = np.concatenate([bones, rel[:, 4:5] - rel[:, 2:3]], axis=1)
    directions = _normalise(bones)
    lengths = np.sqrt((bones * bones).sum(axis=-1))
    arm_length = lengths[:, 0] + lengths[:, 1]
    valid &= np.all(np.isfinite(directions), axis=(1, 2)) & (arm_length > 1e-6)
    return {'valid': valid, 'joints': rel[:, :3], 'directions': directions,
            'arm_length': arm_length}


def hand_features(skeleton, side, spec=None):
    """
    Compute h_t for every frame of a sensor skeleton (batch; same numbers as the stream).

    Parameters
    ----------
    skeleton : SensorSkeleton
        ``times (T,)`` seconds, ``positions (T, 25, 3)`` metres, ``tracking (T, 25)``.
    side : str
        ``'left'`` or ``'right'``.
    spec : HandFeatureSpec, optional
        Defaults to ``HandFeatureSpec()``.

    Returns
    -------
    np.ndarray, shape (T, spec.n_features)
        Weighted features; NaN rows where a needed joint is missing.

    """
    return hand_features_of([skeleton], side, spec)[0]


def hand_features_of(skeletons, side, spec=None):
    """
    :func:`hand_features` of several skeletons, their histories stepped side by side.

    The k-th valid frame of every skeleton goes through one
    :func:`~finger_synth.learn.feature_history.step_histories` (each skeleton keeps its own
    history): the rows are exactly those of :func:`hand_features` one skeleton at a time, at
    a fraction of the cost for many takes.

    Parameters
    ----------
    skeletons : sequence of SensorSkeleton
        As :func:`hand_features` takes one.
    side : str
        ``'left'`` or ``'right'``.
    spec : HandFeatureSpec, optional
        Defaults to ``HandFeatureSpec()``.

    Returns
    -------
    list of np.ndarray, shape (T_k, spec.n_features), one per skeleton.

    """
    check_side(side)
    spec = HandFeatureSpec() if spec is None else spec
    times, geometries = [], []
    for skeleton in skeletons:
        positions = np.asarray(skeleton.positions, float)
        tracking = np.asarray(skeleton.tracking)
        times.append(np.asarray(skeleton.times, float))
        if positions.ndim != 3 or positions.shape[1:] != (len(kinect.JOINTS), 3):
            raise ValueError(f'skeleton.positions: expected shape (T, 25, 3), got '
                             f'{positions.shape}')
        if tracking.shape != positions.shape[:2] or times[-1].shape != positions.shape[:1]:
            raise ValueError(f'skeleton: tracking {tracking.shape} and times '
                             f'{times[-1].shape} do not match positions {positions.shape}')
        geometries.append(arm_geometry(positions, tracking, side, spec))
    rest = np.asarray(spec.rest_wrist[side], float)
    valid = [np.flatnonzero(g['valid']) for g in geometries]
    # The valid frames of all skeletons in one flat table, longest skeleton first: frame k of
    # the skeletons still going is row k of each one's block, and those skeletons a prefix.
    order = sorted(range(len(skeletons)), key=lambda i: -valid[i].size)
    sizes = np.array([valid[i].size for i in order], dtype=int)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
    flat = {name: np.concatenate([geometries[i][name][valid[i]] for i in order])
            for name in ('joints', 'directions', 'arm_length')} if order else {}
    flat_times = np.concatenate([times[i][valid[i]] for i in order]) if order else None
    histories = [FeatureHistory() for _ in order]
    rows = np.empty((int(sizes.sum()), spec.n_features))
    rests = np.broadcast_to(rest, (len(order), 3))
    for k in range(int(sizes[0]) if order else 0):
        n_going = int(np.count_nonzero(sizes > k))
        if n_going == 1:
            row = int(starts[0]) + k
            rows[row] = histories[0].step(float(flat_times[row]), flat['joints'][row],
                                          flat['directions'][row], flat['arm_length'][row],
                                          rest, spec)
            continue
        index = starts[:n_going] + k
        rows[index] = step_histories(histories[:n_going], flat_times[index],
                                     flat['joints'][index], flat['directions'][index],
                                     flat['arm_length'][index], rests[:n_going], spec)
    rows *= spec.weight_vector()
    outs = [np.full((len(t), spec.n_features), np.nan) for t in times]
    for position, i in enumerate(order):
        outs[i][valid[i]] = rows[starts[position]:starts[position] + sizes[position]]
    return outs
