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
One tracked body: its hands' feature streams and estimators, stamp checks and resets.

A body sees its frames in stamp order. A frame whose stamp is not newer than the last one is
dropped (a duplicate, or out of order), unless it jumps back by more than ``restart_jump``
seconds: that is a bridge (or bag) restart, and the body starts over with fresh feature
streams, estimators and output shapers. A forward gap longer than ``gap_reset`` (a body that
was lost and came back) resets the streams and estimators too, because velocities across the
gap mean nothing, but keeps the shapers so that the hands ease back from the fallback pose.
"""

import dataclasses
import enum
from typing import Any, NamedTuple

from finger_synth.learn.estimator_batch import batch_key, filter_hands
from finger_synth.learn.feature_streams import update_body_streams
from finger_synth.synthesis.easing import Mode, OutputShaper
from finger_synth.synthesis.gathering import AssembledFrame

import numpy as np

# Errors an estimator or feature stream may raise on odd but well-formed input; the frame is
# then treated as invalid instead of taking the node down.
NUMERICAL_ERRORS = (ValueError, FloatingPointError, np.linalg.LinAlgError)


class NoticeKind(str, enum.Enum):
    """Things the synthesizer reports to its caller, to log (throttled) and count."""

    NEW_BODY = 'new_body'
    OUT_OF_ORDER = 'out_of_order'
    DUPLICATE = 'duplicate'
    RESTART = 'restart'
    GAP_RESET = 'gap_reset'
    INVALID = 'invalid'
    LOST = 'lost'
    DROPPED = 'dropped'
    TOO_MANY_BODIES = 'too_many_bodies'
    BAD_INPUT = 'bad_input'
    NO_CLOCK = 'no_clock'


class Notice(NamedTuple):
    """One report: what happened, to which body, at which stamp (ns), in words."""

    kind: NoticeKind
    body_id: int
    stamp_ns: int
    detail: str = ''


@dataclasses.dataclass
class HandResult:
    """
    One hand's published pose for one frame.

    ``fingers`` (n_joints,) radians; ``mode`` where it came from; ``estimate`` the estimator's
    EstimatorOutput for this frame (None on a lost-body fallback frame).
    """

    side: str
    fingers: np.ndarray
    mode: Mode
    estimate: Any = None


@dataclasses.dataclass
class BodyResult:
    """
    Everything published for one body and one stamp.

    ``names`` and ``positions`` (n,) radians are the JointState content (left hand first);
    ``lost`` is True for a frame made up by the fallback while the body is not seen.
    """

    body_id: int
    stamp_ns: int
    names: list
    positions: np.ndarray
    hands: dict
    lost: bool = False


class HandPipeline:
    """
    Estimator and output shaper of one hand (its features come from the body's stream).

    ``estimator`` is a :class:`~finger_synth.learn.estimator.FingerEstimator`; ``lower``/``upper``
    (n_joints,) radians clip the estimate (None: no clipping).
    """

    def __init__(self, side: str, estimator, shaper: OutputShaper, joint_names: list,
                 lower: np.ndarray | None = None, upper: np.ndarray | None = None):
        self.side = side
        self.estimator = estimator
        self.shaper = shaper
        self.joint_names = list(joint_names)
        self.lower = lower
        self.upper = upper

    def reset(self, shaper: bool = True):
        """Restart the estimator (and the shaper unless ``shaper`` is False)."""
        self.estimator.reset()
        if shaper:
            self.shaper.reset()

    def step(self, features, frame: AssembledFrame, failure: str = '',
             estimate=None) -> tuple[HandResult, str]:
        """
        Run one frame's (n_hand,) ``features``; return the result and '' or why it was invalid.

        ``failure`` says why the features could not be computed (``features`` is then unused);
        ``estimate`` is the estimator's output for ``features`` when the caller ran it with
        other hands' (:func:`shared_estimates`), or the error that run raised; None runs the
        estimator here.
        """
        problem = failure
        valid = False
        fingers = self.shaper.relaxed_pose
        if not failure:
            try:
                if estimate is None:
                    estimate = self.estimator.filter(features)
                elif isinstance(estimate, Exception):
                    raise estimate
                fingers = self._clip(np.asarray(estimate.fingers, dtype=float))
                valid = bool(estimate.valid)
                if not valid:
                    problem = 'missing joints' if not frame.complete else 'non-finite features'
            except NUMERICAL_ERRORS as error:
                estimate = None
                problem = f'{type(error).__name__}: {error}'
        pose, mode = self.shaper.update(fingers, valid, frame.stamp_ns * 1e-9)
        return HandResult(self.side, pose, mode, estimate), problem

    def fall_back(self, stamp_ns: int) -> HandResult:
        """Fallback pose for a frame the body did not deliver."""
        pose, mode = self.shaper.fall_back(stamp_ns * 1e-9)
        return HandResult(self.side, pose, mode, None)

    def _clip(self, fingers: np.ndarray) -> np.ndarray:
        if self.lower is None:
            return fingers
        # The two ufuncs: np.clip's Python dispatch costs more than the clipping of 20 values.
        return np.minimum(np.maximum(fingers, self.lower), self.upper)


class StartedFrame(NamedTuple):
    """A frame between :meth:`BodySynthesizer.begin` and ``finish``: its hand feature rows."""

    frame: AssembledFrame
    rows: Any  # (n_hands, n_hand) features, or a None per hand when they failed
    failure: str  # why the features could not be computed, '' when they could


def shared_estimates(started: list) -> dict:
    """
    Return the estimates of several bodies' hands, one array step per model they share.

    Parameters
    ----------
    started
        ``[(BodySynthesizer, StartedFrame), ...]``, one frame per body.

    Returns
    -------
    ``{body_id: {side: EstimatorOutput}}`` for the hands whose estimator shares its
    :func:`~finger_synth.learn.estimator_batch.batch_key` with another hand of ``started``
    (:func:`~finger_synth.learn.estimator_batch.filter_hands`, outputs within 1e-12 of each
    hand's own ``filter``); the value is the error instead where that step raised. Every other
    hand runs its own ``filter`` in :meth:`BodySynthesizer.finish`.

    """
    groups = {}  # batch key -> [(body id, side, estimator, row)]
    for body, frame in started:
        if frame.failure:
            continue
        for (side, hand), row in zip(body.hands.items(), frame.rows):
            groups.setdefault(batch_key(hand.estimator), []).append(
                (body.body_id, side, hand.estimator, row))
    shared = {}
    for members in groups.values():
        if len(members) < 2:
            continue
        try:
            outputs = filter_hands([m[2] for m in members], np.stack([m[3] for m in members]))
        except NUMERICAL_ERRORS as error:
            outputs = [error] * len(members)
        for (body_id, side, _, _), output in zip(members, outputs):
            shared.setdefault(body_id, {})[side] = output
    return shared


def begin_bodies(bodies_frames: list, receive_ns: int) -> list:
    """
    :meth:`BodySynthesizer.begin` of distinct bodies, their features in one geometry step.

    ``bodies_frames`` is a list of (BodySynthesizer, AssembledFrame), one per body; returns
    (StartedFrame or None, notices) per entry, as ``begin`` of each would
    (:func:`~finger_synth.learn.feature_streams.update_body_streams`, rows bit-identical).
    A frame the joint step refuses (it raises before any history moves) sends every body
    through its own step, so that only that body's frame fails.
    """
    out, going = [], []
    for body, frame in bodies_frames:
        accepted, notices = body._accept(frame, receive_ns)
        out.append([None, notices])
        if accepted:
            going.append((len(out) - 1, body, frame))
    try:
        rows = update_body_streams([body.features for _, body, _ in going],
                                   [frame.frame for _, _, frame in going])
    except NUMERICAL_ERRORS:
        rows = None
    for k, (i, body, frame) in enumerate(going):
        out[i][0] = body._started(frame) if rows is None else StartedFrame(frame, rows[k], '')
    return [tuple(entry) for entry in out]


class BodySynthesizer:
    """
    All hands of one body, with the stamp checks that decide drop, reset or run.

    Parameters
    ----------
    body_id : int
    features : BodyFeatureStream
        The hand features of every side of ``hands``, rows in the same order.
    hands : dict of side -> HandPipeline
        In publishing order (left before right).
    restart_jump : float
        A stamp this many seconds or more behind the last one means a restart.
    gap_reset : float
        A forward gap longer than this (s) resets streams and estimators.

    """

    def __init__(self, body_id: int, features, hands: dict, restart_jump: float = 1.0,
                 gap_reset: float = 0.25):
        self.body_id = body_id
        self.features = features
        self.hands = hands
        # Built once: every result of this body shares it (read-only).
        self._names = [name for hand in hands.values() for name in hand.joint_names]
        self.restart_jump = restart_jump
        self.gap_reset = gap_reset
        self.last_stamp_ns = None  # newest stamp processed (input clock)
        self.last_receive_ns = None  # node-clock time the newest frame arrived
        self.lost = False

    def names(self) -> list:
        """Names of this body's JointState (left hand first, then right)."""
        return list(self._names)

    def begin(self, frame: AssembledFrame, receive_ns: int
              ) -> tuple['StartedFrame | None', list]:
        """
        First half of a frame (then :meth:`finish`): stamp checks, resets, the hand features.

        Returns (the frame to :meth:`finish`, or None when it is dropped, notices so far).
        """
        accepted, notices = self._accept(frame, receive_ns)
        if not accepted:
            return None, notices
        return self._started(frame), notices

    def _started(self, frame: AssembledFrame) -> 'StartedFrame':
        try:
            return StartedFrame(frame, self.features.update(frame.frame), '')
        except NUMERICAL_ERRORS as error:
            return StartedFrame(frame, [None] * len(self.hands),
                                f'{type(error).__name__}: {error}')

    def _accept(self, frame: AssembledFrame, receive_ns: int) -> tuple[bool, list]:
        """Stamp checks and resets: (whether the frame goes on, notices)."""
        notices = []
        stamp = frame.stamp_ns
        if self.last_stamp_ns is not None:
            behind = (self.last_stamp_ns - stamp) * 1e-9
            if behind >= self.restart_jump:
                notices.append(Notice(NoticeKind.RESTART, self.body_id, stamp,
                                      f'stamp jumped back {behind:.3f} s: estimators reset'))
                self.reset()
            elif stamp == self.last_stamp_ns:
                return False, [Notice(NoticeKind.DUPLICATE, self.body_id, stamp,
                                      'stamp already processed: frame dropped')]
            elif behind > 0:
                return False, [Notice(NoticeKind.OUT_OF_ORDER, self.body_id, stamp,
                                      f'stamp {behind * 1e3:.1f} ms behind the last one: '
                                      'frame dropped')]
            elif -behind > self.gap_reset:
                notices.append(Notice(NoticeKind.GAP_RESET, self.body_id, stamp,
                                      f'{-behind:.3f} s since the last frame: '
                                      'estimators reset'))
                self.features.reset()
                for hand in self.hands.values():
                    hand.reset(shaper=False)
        self.last_stamp_ns = stamp
        self.last_receive_ns = receive_ns
        self.lost = False
        return True, notices

    def finish(self, started: 'StartedFrame', notices: list,
               estimates: dict | None = None) -> tuple[BodyResult, list]:
        """
        Second half of a frame (after :meth:`begin`): every hand's estimator and shaper.

        ``estimates`` maps a side to its estimate of this frame when it was run with other
        bodies' hands (:func:`shared_estimates`); the other hands run their own.
        """
        frame, stamp = started.frame, started.frame.stamp_ns
        estimates = estimates or {}
        results = {}
        for (side, hand), row in zip(self.hands.items(), started.rows):
            result, problem = hand.step(row, frame, started.failure, estimates.get(side))
            results[side] = result
            if problem:
                notices.append(Notice(NoticeKind.INVALID, self.body_id, stamp,
                                      f'{side} hand: {problem}: output {result.mode.value}'))
        return self._result(stamp, results, lost=False), notices

    def fall_back(self, receive_ns: int) -> BodyResult:
        """
        Fallback frame while the body is not seen, stamped on the input clock.

        The stamp is the last input stamp plus the node-clock time since it arrived, so that
        the shapers' time stays on one clock whatever clock the bridge stamps with.
        """
        self.lost = True
        stamp = self.last_stamp_ns + (receive_ns - self.last_receive_ns)
        results = {side: hand.fall_back(stamp) for side, hand in self.hands.items()}
        return self._result(stamp, results, lost=True)

    def reset(self):
        """Start over: fresh streams, estimators and shapers, no stamp history."""
        self.features.reset()
        for hand in self.hands.values():
            hand.reset()
        self.last_stamp_ns = None

    def _result(self, stamp: int, results: dict, lost: bool) -> BodyResult:
        positions = np.concatenate([r.fingers for r in results.values()])
        return BodyResult(self.body_id, stamp, self._names, positions, results, lost)
