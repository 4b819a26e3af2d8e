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
A ridge regression of the fingers on h_t, fitted under sensor noise, blended into the output.

Why (issue 10, README "Tried on real captures"): on real conversational takes the HHMM's
per-state finger means correlate with the capture at 0.1 to 0.2, while one linear regression
of the fingers on h_t reaches 0.25 to 0.36; on the labelled corpora the HHMM is far better
than any linear read-out. Half of each, the ridge through its own follower, was better than
either alone on all four data sets measured.

Why under sensor noise: a regression fitted on the clean training features gives large gains
to features that hardly move in training (an idle arm: the solo corpus), and at runtime the
sensor's jitter on those features passes through them (the pooled regression's motion ratio
2.6 on the solo corpus). Fitted on the features the simulated Kinect delivers
(:class:`~finger_synth.sensor.simulator.SimulatedSensor`, seeded per take), the noise is in the
regressors and the ridge gives such features the small gains they deserve (errors in
variables); the solo corpus then gains from the blend instead of losing.

:func:`fit_ridge_readout` is called by training (``TrainingParams.readout_ridge``), the gain and
offset are stored with the hand's model (``readout_gain``, ``readout_offset``), and
:class:`RidgeBlend` mixes them into the estimator's output
(``FingerEstimator(readout_blend=...)``).
"""

from finger_synth.learn.features import hand_features_of
from finger_synth.learn.readout import CriticalFollower, follow_many
from finger_synth.sensor.simulator import SensorNoise, SimulatedSensor
import numpy as np

# Standard deviations below this (features in their own units) are constant columns: no gain.
_CONSTANT_STD = 1e-9
# Time constant of the ridge estimate's own follower, frames. 5 kept the solo corpus's jerk
# ratio at 1.0 with the fixed share 0.4; with the learned share (0.65 to 0.85 for solo's idle
# arm) it let that hand's sensor jitter through (solo seed 1: jerk ratio 2.32). 6 brings it
# back inside 0.5 to 2 (1.95); 8 did too (1.88) but cost joerg seed 0 a frame of lag (README,
# "The ridge share learned in training").
RIDGE_FOLLOW_TIME = 6.0
# ``readout_blend`` LEARNED_BLEND: the share training learned for the model
# (:mod:`~finger_synth.learn.readout_share`); a model file without one (written before it was
# learned) runs with UNLEARNED_BLEND, the fixed share shipped before.
LEARNED_BLEND = -1.0
UNLEARNED_BLEND = 0.4


def sensor_rows(takes, sides, spec, seed=0, noise=None):
    """
    Hand features and fingers of the training takes as a simulated sensor delivers them.

    Each take is recorded once for all ``sides`` (the same recording for both hands).

    Parameters
    ----------
    takes : list[finger_synth.learn.takes.Take]
        Training takes (at the training rate).
    sides : sequence of str
        ``'left'`` and/or ``'right'``.
    spec : HandFeatureSpec
        The model's final feature specification.
    seed : int
        Take i is recorded with sensor seed ``seed + i``.
    noise : SensorNoise or None
        The sensor's degradations (default ``SensorNoise()``, the simulated Kinect).

    Returns
    -------
    dict side -> (features, fingers) : (N, H) hand features and (N, F) finger angles in
        radians, the delivered frames of all takes with finite features of that hand.

    """
    noise = SensorNoise() if noise is None else noise
    sensors = [SimulatedSensor(noise, seed + index).apply(take.skeleton)
               for index, take in enumerate(takes)]
    rows = {}
    for side in sides:
        features, fingers = [], []
        for take, sensor, hand in zip(takes, sensors, hand_features_of(sensors, side, spec)):
            delivered = np.searchsorted(np.asarray(take.skeleton.times), sensor.times)
            finite = np.all(np.isfinite(hand), axis=1)
            features.append(hand[finite])
            fingers.append(take.fingers[side][delivered][finite])
        rows[side] = (np.concatenate(features), np.concatenate(fingers))
    return rows


def fit_ridge(features, fingers, ridge):
    """
    Ridge regression of the fingers on standardised hand features.

    Parameters
    ----------
    features : np.ndarray, shape (N, H)
        Hand features, finite.
    fingers : np.ndarray, shape (N, F)
        Finger angles, radians.
    ridge : float
        Penalty relative to the standardised features' own scale (>= 0): the normal
        equations are ``(Z'Z + ridge N I) W = Z'(Y - mean)``, so 1 shrinks every gain about as
        much as one feature's whole variance.

    Returns
    -------
    (gain, offset) : gain (F, H) radians per feature unit and offset (F,) radians, so that the
        estimate of a frame is ``offset + gain @ h``.

    Raises
    ------
    ValueError: mismatched or empty rows, or a negative penalty.

    """
    features = np.asarray(features, dtype=np.float64)
    fingers = np.asarray(fingers, dtype=np.float64)
    if features.ndim != 2 or fingers.ndim != 2 or len(features) != len(fingers) \
            or not len(features):
        raise ValueError(f'fit_ridge: features {features.shape} and fingers {fingers.shape} '
                         'must be (N, H) and (N, F) with the same N > 0')
    if not ridge >= 0:
        raise ValueError(f'fit_ridge: ridge must be >= 0, got {ridge}')
    mean_h = features.mean(axis=0)
    mean_f = fingers.mean(axis=0)
    scale = features.std(axis=0)
    moving = scale > _CONSTANT_STD
    scale = np.where(moving, scale, 1.0)
    z = (features - mean_h) / scale * moving
    normal = z.T @ z + ridge * len(z) * np.eye(z.shape[1])
    # A constant column has a zero row and column: the penalty keeps the system regular
    # when ridge > 0; with ridge 0 its unit diagonal does.
    normal[~moving, ~moving] += 1.0
    weights = np.linalg.solve(normal, z.T @ (fingers - mean_f))
    gain = (weights / scale[:, None]).T
    return gain, mean_f - gain @ mean_h


def fit_ridge_readout(takes, sides, spec, ridge, seed=0, noise=None):
    """
    Fit each hand's ridge read-out on the training takes recorded by the simulated sensor.

    Parameters
    ----------
    takes, sides, spec, seed, noise
        As :func:`sensor_rows`.
    ridge : float
        As :func:`fit_ridge`.

    Returns
    -------
    dict side -> (gain, offset) : (F, H) and (F,), as :func:`fit_ridge`.

    """
    return {side: fit_ridge(features, fingers, ridge) for side, (features, fingers)
            in sensor_rows(takes, sides, spec, seed, noise).items()}


class RidgeBlend:
    """
    Mix a ridge read-out into the estimator's output: ``(1 - b) y + b follow(offset + G h)``.

    The ridge estimate passes through its own
    :class:`~finger_synth.learn.readout.CriticalFollower` (full feed-forward) first: it moves
    every frame with the sensor's jitter, which the HHMM's state means do not
    (:data:`RIDGE_FOLLOW_TIME`).

    Parameters
    ----------
    gain : np.ndarray, shape (F, H)
    offset : np.ndarray, shape (F,)
    blend : float
        ``b`` in [0, 1], the ridge's share of the output.
    follow_time : float
        Time constant of the ridge's follower, frames (0: none).

    """

    def __init__(self, gain, offset, blend, follow_time):
        """Store the read-out; ValueError for a blend outside [0, 1] or a bad shape."""
        self.gain = np.asarray(gain, dtype=np.float64)
        self.offset = np.asarray(offset, dtype=np.float64)
        if self.gain.ndim != 2 or self.offset.shape != self.gain.shape[:1]:
            raise ValueError(f'readout gain {self.gain.shape} and offset {self.offset.shape} '
                             'must be (F, H) and (F,)')
        if not 0.0 <= blend <= 1.0:
            raise ValueError(f'readout_blend must be in [0, 1], got {blend}')
        if not follow_time >= 0:
            raise ValueError(f'readout_follow_time must be >= 0 frames, got {follow_time}')
        self.blend = float(blend)
        self.follow_time = float(follow_time)
        self.reset()

    def reset(self):
        """Forget the follower's state."""
        self._follower = (CriticalFollower(self.follow_time, 1.0) if self.follow_time > 0
                          else None)
        self._last = None

    def blended(self, fingers, ridge):
        """Return ``(1 - b) fingers + b ridge``: arrays of one shape (..., F), radians."""
        return (1.0 - self.blend) * fingers + self.blend * ridge

    def mix(self, h, fingers):
        """
        Blend one valid frame.

        Parameters
        ----------
        h : np.ndarray, shape (H,)
            The frame's hand features (finite).
        fingers : np.ndarray, shape (F,)
            The HHMM's output for the frame, radians.

        Returns
        -------
        np.ndarray, shape (F,): the blended output, radians.

        """
        ridge = self.offset + self.gain @ h
        if self._follower is not None:
            ridge = self._follower.update(ridge)
        self._last = ridge
        return self.blended(fingers, ridge)

    def hold(self, fingers):
        """
        Blend a missing frame: the ridge part holds where it was (no velocity).

        Parameters
        ----------
        fingers : np.ndarray, shape (F,)
            The HHMM's held output, radians.

        Returns
        -------
        np.ndarray, shape (F,): the blended held output (``fingers`` before any valid frame).

        """
        if self._last is None:
            return fingers
        if self._follower is not None:
            self._last = self._follower.hold()
        return self.blended(fingers, self._last)


def mix_many(blends, hand_frames, fingers):
    """
    :meth:`RidgeBlend.mix` of several blends of one read-out at once.

    Parameters
    ----------
    blends
        B RidgeBlends of one gain, offset, blend and follow time (the hands of one model).
    hand_frames : np.ndarray, shape (B, H)
        Each frame's hand features (finite).
    fingers : np.ndarray, shape (B, F)
        The HHMM's outputs, radians.

    Returns
    -------
    np.ndarray, shape (B, F): the blended outputs (each row that blend's ``mix`` up to
    rounding: the ridge estimates are one product).

    """
    first = blends[0]
    ridge = hand_frames @ first.gain.T + first.offset
    if first._follower is not None:
        ridge = follow_many([b._follower for b in blends], ridge)
    for blend, row in zip(blends, ridge):
        blend._last = row
    return first.blended(fingers, ridge)


def learned_blend(hhmm):
    """
    Return the share ``readout_blend`` LEARNED_BLEND stands for with ``hhmm``.

    Parameters
    ----------
    hhmm
        a fitted HierarchicalHMM.

    Returns
    -------
    float: 0 without a ridge read-out, its learned ``readout_share_``, or
    :data:`UNLEARNED_BLEND` for a read-out trained without one.

    """
    if getattr(hhmm, 'readout_gain_', None) is None:
        return 0.0
    share = getattr(hhmm, 'readout_share_', None)
    return UNLEARNED_BLEND if share is None else float(share)


def ridge_blend(hhmm, blend, follow_time=RIDGE_FOLLOW_TIME):
    """
    Return the :class:`RidgeBlend` an estimator of ``hhmm`` runs, or None for ``blend`` 0.

    ``FingerEstimator(readout_blend=b)`` calls this; the model must have been trained with
    the training parameter ``readout_ridge`` when ``b > 0``.

    Parameters
    ----------
    hhmm
        a fitted HierarchicalHMM (its ``readout_gain_`` and ``readout_offset_``).
    blend
        the ridge's share in [0, 1], or :data:`LEARNED_BLEND` for the model's own
        (:func:`learned_blend`).
    follow_time
        As :class:`RidgeBlend`.

    Raises
    ------
    ValueError: ``blend`` outside [0, 1] (and not LEARNED_BLEND), or above 0 for a model
        without a read-out.

    """
    if blend == LEARNED_BLEND:
        blend = learned_blend(hhmm)
    if not 0.0 <= blend <= 1.0:
        raise ValueError(f'readout_blend must be in [0, 1] or {LEARNED_BLEND:g} (the share '
                         f'learned in training), got {blend}')
    if blend == 0:
        return None
    if getattr(hhmm, 'readout_gain_', None) is None:
        raise ValueError('readout_blend > 0 needs a model trained with the training parameter '
                         'readout_ridge (this model has no ridge read-out)')
    return RidgeBlend(hhmm.readout_gain_, hhmm.readout_offset_, blend, follow_time)
