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
Figures of merit for synthesized finger motion: estimation rate, angle error, smoothness.

The decision rule of the estimation rate is fixed here and nowhere else: a labelled gesture
is *estimated as* the class holding most output weight summed over the gesture's labelled
frames. A frame's output weight is spread over the sources its output came from: for the
HHMM the normalised posterior of the sub-models whose states make the output (those of the
likeliest phase for equation 9, all for the mixture), each sub-model voting for its class
label; for the k-NN baseline 1 for the neighbours' majority class; for the segment
search 1 for the matched segment. Weight on unlabelled sources abstains, and so does a
frame with held output (lost input). A gesture on which every frame abstains is
*unassigned* and counts as wrong. Ties go to the class named first in ``classes``, so the
rule is deterministic.

Hand weighting (:func:`hand_engagement`, :data:`DECISION_RULE`). With both hands scored, a
hand's frame votes in proportion to how engaged that hand is: its wrist distance from rest at
the frame (arm lengths) times its mean wrist speed over the gesture's labelled frames (arm
lengths / s), both from the held-out take's own streamed features. The labels name the
gesture, not the hand: during a one-handed gesture the idle hand sits at rest (distance near
0) or is held still where an earlier gesture left it (speed near 0), and its sub-models,
trained on such stretches of every class, would otherwise vote as loudly as the gesturing
hand's. No frame outside the gesture is used, as before. Chosen on development corpora of other
seeds (7 and 8), by leave-one-take-out, among per-frame distance, speed and gesture-level
variants (leave-one-take-out, our untuned settings: seed 7 86.4 % with an unweighted sum,
``hand_votes='sum'`` in the protocol, 96.6 % with this rule; seed 8 83.0 % and 97.7 %).
"""

from dataclasses import dataclass

from finger_synth.evaluation.motion_scoring import motion_figures, motion_summary
import numpy as np


@dataclass
class Gesture:
    """One labelled gesture of a take: frames ``start`` (inclusive) to ``end`` (exclusive)."""

    take: str
    label: str
    start: int
    end: int


def gestures_from_frame_labels(take, frame_labels):
    """
    Return the gestures of a take as runs of equal non-empty per-frame labels.

    ``take`` names the take (copied into each :class:`Gesture`); ``frame_labels`` is a sequence
    (T,) of str, ``''`` for frames outside any gesture. Returns a list of :class:`Gesture`, in
    time order.
    """
    gestures = []
    start = None
    previous = ''
    for index, label in enumerate(list(frame_labels) + ['']):
        label = str(label)
        if label != previous:
            if previous:
                gestures.append(Gesture(take, previous, start, index))
            start = index
            previous = label
    return gestures


def label_weights(labels, classes):
    """
    Return one-hot class weights (n, C) for per-frame source labels (n,) of str.

    A label outside ``classes`` (e.g. ``''``) gives a zero row: the frame abstains.
    """
    index = {name: i for i, name in enumerate(classes)}
    weights = np.zeros((len(labels), len(classes)))
    for row, label in enumerate(labels):
        column = index.get(str(label))
        if column is not None:
            weights[row, column] = 1.0
    return weights


def decide_class(class_weights, classes):
    """
    Return the class holding most output weight summed over a gesture's frames, or ``''``.

    ``class_weights`` (n, C) is the output weight per frame and class (a row of zeros abstains;
    rows need not sum to one); ``classes`` the list (C,) of class names, the column order; ties
    go to the first. ``''`` is returned when every frame abstains.
    """
    class_weights = np.asarray(class_weights, dtype=float).reshape(-1, len(classes))
    totals = class_weights.sum(axis=0)
    if not np.any(totals > 0):
        return ''
    return classes[int(np.argmax(totals))]


DECISION_RULE = ('a labelled gesture is estimated as the class holding most output weight '
                 'summed over its labelled frames; the frame weight of each hand is scaled by '
                 'the engagement of that hand: its streamed wrist distance from the training '
                 'rest at the frame (arm lengths) times its mean streamed wrist speed over the '
                 'labelled frames of the gesture (arm lengths / s); ties to the first class; '
                 'a gesture with no weight is unassigned (wrong)')


def hand_engagement(distance, speed, frame_index, gestures):
    """
    Return the vote scale (T,) of one hand: distance from rest times gesture mean speed.

    ``distance`` (T,) is the wrist distance from rest per delivered frame, arm lengths (NaN on a
    frame with a lost arm joint: counts 0); ``speed`` (T,) the wrist speed per delivered frame,
    arm lengths / s (NaN: 0); ``frame_index`` (T,) int the source frame number of each row;
    ``gestures`` a list of :class:`Gesture` (source frame numbers, end exclusive). The scale is
    float >= 0: ``distance[t] * mean(speed over t's gesture)`` inside a gesture, 0 on frames
    outside every gesture (they never vote).
    """
    distance = np.nan_to_num(np.asarray(distance, dtype=float), nan=0.0)
    speed = np.nan_to_num(np.asarray(speed, dtype=float), nan=0.0)
    frame_index = np.asarray(frame_index)
    if not (distance.shape == speed.shape == frame_index.shape) or distance.ndim != 1:
        raise ValueError('distance %s, speed %s and frame_index %s must all be (T,)'
                         % (distance.shape, speed.shape, frame_index.shape))
    scale = np.zeros(len(distance))
    for gesture in gestures:
        inside = (frame_index >= gesture.start) & (frame_index < gesture.end)
        if np.any(inside):
            scale[inside] = np.maximum(distance[inside], 0.0) * np.maximum(
                speed[inside], 0.0).mean()
    return scale


def confusion_matrix(true_labels, estimated_labels, classes):
    """
    Return the row-normalised confusion matrix and the unassigned share per true class.

    Parameters
    ----------
    true_labels
        sequence (G,) of true class names, one per gesture.
    estimated_labels
        sequence (G,) of estimated class names, ``''`` when unassigned.
    classes
        list (C,) of class names, the row and column order.

    Returns
    -------
    (rates (C, C) rows true class, columns estimated class, each row the share of that class's
    gestures; unassigned (C,) share of each class's gestures left unassigned; counts (C,) gestures
    per true class). Rows of a class with no gesture are zero.

    """
    if len(true_labels) != len(estimated_labels):
        raise ValueError('true_labels has %d entries but estimated_labels has %d'
                         % (len(true_labels), len(estimated_labels)))
    index = {name: i for i, name in enumerate(classes)}
    hits = np.zeros((len(classes), len(classes)))
    unassigned = np.zeros(len(classes))
    counts = np.zeros(len(classes), dtype=np.int64)
    for true, estimated in zip(true_labels, estimated_labels):
        if true not in index:
            raise ValueError('true class %r is not one of %s' % (true, classes))
        row = index[true]
        counts[row] += 1
        if estimated in index:
            hits[row, index[estimated]] += 1
        else:
            unassigned[row] += 1
    with np.errstate(invalid='ignore', divide='ignore'):
        scale = np.where(counts > 0, 1.0 / np.maximum(counts, 1), 0.0)
    return hits * scale[:, None], unassigned * scale, counts


def estimation_rate(true_labels, estimated_labels):
    """Return the share (0..1) of gestures whose estimated class equals the true one."""
    if len(true_labels) == 0:
        return float('nan')
    hits = sum(1 for t, e in zip(true_labels, estimated_labels) if t == e)
    return hits / len(true_labels)


def per_frame_error_deg(estimated, truth):
    """
    Return the per-frame RMS finger angle error (T,) in degrees.

    ``estimated`` and ``truth`` are (T, n_finger) radians; the error is NaN on frames where
    either side has a non-finite angle.
    """
    estimated = np.asarray(estimated, dtype=float)
    truth = np.asarray(truth, dtype=float)
    if estimated.shape != truth.shape or estimated.ndim != 2:
        raise ValueError('estimated %s and truth %s must both be (T, n_finger)'
                         % (estimated.shape, truth.shape))
    with np.errstate(invalid='ignore'):
        return np.degrees(np.sqrt(np.mean((estimated - truth) ** 2, axis=1)))


def error_summary_deg(frame_errors):
    """Return (RMS, 95th percentile) in degrees of per-frame errors, ignoring NaN frames."""
    frame_errors = np.asarray(frame_errors, dtype=float)
    frame_errors = frame_errors[np.isfinite(frame_errors)]
    if frame_errors.size == 0:
        return float('nan'), float('nan')
    return (float(np.sqrt(np.mean(frame_errors ** 2))),
            float(np.percentile(frame_errors, 95)))


def squared_jerk_sum(angles, frame_index, dt):
    """
    Return (sum of squared jerk, number of jerk samples) of a finger angle stream.

    Jerk is the third finite difference divided by ``dt ** 3``, taken only over four
    consecutive frames (``frame_index`` steps of one), so a dropped frame never reads as
    a jump. ``angles`` (T, n_finger) radians, ``frame_index`` (T,) int the source frame number
    of each row (gaps allowed), ``dt`` the frame period in seconds. Returns (float rad^2/s^6
    summed over joints and samples, int number of samples).
    """
    angles = np.asarray(angles, dtype=float)
    frame_index = np.asarray(frame_index)
    if len(angles) < 4:
        return 0.0, 0
    jerk = (angles[3:] - 3 * angles[2:-1] + 3 * angles[1:-2] - angles[:-3]) / dt ** 3
    consecutive = (frame_index[3:] - frame_index[:-3]) == 3
    finite = np.all(np.isfinite(jerk), axis=1)
    keep = consecutive & finite
    return float(np.sum(jerk[keep] ** 2)), int(np.count_nonzero(keep) * angles.shape[1])


def jerk_ratio(estimated, truth, frame_index, dt):
    """
    Return mean squared jerk of ``estimated`` over that of ``truth`` on the same frames.

    1 means as smooth as the captured motion; above 1 jittery, below 1 over-smoothed.
    ``estimated`` and ``truth`` are (T, n_finger) radians on the same frames, ``frame_index``
    (T,) int the source frame numbers, ``dt`` the frame period in seconds.
    """
    estimated_sum, _ = squared_jerk_sum(estimated, frame_index, dt)
    truth_sum, _ = squared_jerk_sum(truth, frame_index, dt)
    if truth_sum <= 0:
        return float('nan')
    return estimated_sum / truth_sum


class MethodScore:
    """Accumulates one method's outputs over many held-out takes and summarises them."""

    def __init__(self, classes, dt):
        """Start empty for ``classes`` (list of str) at frame period ``dt`` seconds."""
        self.classes = list(classes)
        self.dt = dt
        self.true_labels = []
        self.estimated_labels = []
        self.frame_errors = []
        self.jerk_estimated = 0.0
        self.jerk_truth = 0.0
        self.per_take = []

    def add_take(self, take, estimated, truth, frame_index, class_weights, gestures,
                 reference=None, source=None):
        """
        Score one held-out take.

        Parameters
        ----------
        take
            name of the take.
        estimated
            (T, n_finger) radians, the method's output per received frame.
        truth
            (T, n_finger) radians, ground truth on the same frames.
        frame_index
            (T,) int, source frame number of each row.
        class_weights
            (T, C) output weight per row and class (zeros abstain).
        gestures
            list of :class:`Gesture` of this take (frame numbers of the source).
        reference
            optional (T, n_finger) radians, the reference output on the same frames (the mean pose
            of the fold) for ``finger_rmse_ratio``.
        source
            optional name of the take this held-out stretch was cut from (a block of ``blocks:K``);
            default ``take``.

        Returns
        -------
        dict, the take's row for the report (also the motion figures of :func:`motion_figures` and,
        with ``reference``, ``reference_rmse_deg`` and ``finger_rmse_ratio``).

        """
        frame_index = np.asarray(frame_index)
        class_weights = np.asarray(class_weights, dtype=float)
        if class_weights.shape != (len(frame_index), len(self.classes)):
            raise ValueError('class_weights: expected shape (%d, %d), got %s'
                             % (len(frame_index), len(self.classes), class_weights.shape))
        errors = per_frame_error_deg(estimated, truth)
        self.frame_errors.append(errors)
        est_jerk, _ = squared_jerk_sum(estimated, frame_index, self.dt)
        true_jerk, _ = squared_jerk_sum(truth, frame_index, self.dt)
        self.jerk_estimated += est_jerk
        self.jerk_truth += true_jerk
        hits = 0
        decided = []
        for gesture in gestures:
            inside = (frame_index >= gesture.start) & (frame_index < gesture.end)
            estimated_class = decide_class(class_weights[inside], self.classes)
            self.true_labels.append(gesture.label)
            self.estimated_labels.append(estimated_class)
            decided.append([gesture.label, estimated_class])
            hits += estimated_class == gesture.label
        rmse, p95 = error_summary_deg(errors)
        row = {
            'take': take,
            'frames': int(len(frame_index)),
            'gestures': len(gestures),
            'correct': int(hits),
            'estimation_rate': hits / len(gestures) if gestures else None,
            'finger_rmse_deg': rmse,
            'finger_p95_deg': p95,
            'jerk_ratio': est_jerk / true_jerk if true_jerk > 0 else None,
            'decisions': decided,
            'source': take if source is None else source,
        }
        if reference is not None:
            reference_rmse, _ = error_summary_deg(per_frame_error_deg(reference, truth))
            row['reference_rmse_deg'] = _finite_or_none(reference_rmse)
            row['finger_rmse_ratio'] = (rmse / reference_rmse if reference_rmse > 0
                                        and np.isfinite(rmse) else None)
        figures = motion_figures(estimated, truth)
        for key in ('finger_corr', 'motion_ratio', 'lag_frames'):
            row[key] = figures[key]
        self.per_take.append(row)
        return row

    def summary(self, with_classes=True):
        """
        Return the report figures: rate, confusion, RMS/p95 degrees, jerk ratio, per take.

        With ``with_classes`` False (a method that never names a class, e.g. the mean
        pose) the rate and confusion are ``None``.
        """
        errors = (np.concatenate(self.frame_errors) if self.frame_errors
                  else np.zeros(0))
        rmse, p95 = error_summary_deg(errors)
        result = {
            'estimation_rate': None,
            'confusion': None,
            'unassigned': None,
            'gestures_per_class': None,
            'finger_rmse_deg': _finite_or_none(rmse),
            'finger_p95_deg': _finite_or_none(p95),
            'jerk_ratio': (self.jerk_estimated / self.jerk_truth
                           if self.jerk_truth > 0 else None),
            'per_take': self.per_take,
        }
        result.update(motion_summary(self.per_take))
        if with_classes:
            rates, unassigned, counts = confusion_matrix(
                self.true_labels, self.estimated_labels, self.classes)
            result['estimation_rate'] = _finite_or_none(
                estimation_rate(self.true_labels, self.estimated_labels))
            result['confusion'] = rates.tolist()
            result['unassigned'] = unassigned.tolist()
            result['gestures_per_class'] = counts.tolist()
        return result


def _finite_or_none(value):
    return float(value) if np.isfinite(value) else None
