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
Many bodies at once: TF in, one BodyResult per body and input frame out.

FingerSynthesizer is the whole node without ROS. ``process`` takes the transforms of one TF
message and the node-clock time it arrived; ``tick`` is called periodically and handles bodies
that went quiet (their waiting incomplete frame, then fallback frames, then dropping them).
One estimator set per body is created when the body first appears, up to ``max_bodies``.
"""

import dataclasses
from typing import Callable, Iterable

from finger_synth.learn.estimator import OUTPUT_MODES
from finger_synth.learn.feature_streams import BodyFeatureStream
from finger_synth.learn.features import HandFeatureSpec
from finger_synth.learn.readout_defaults import (LEARNED_BLEND, READOUT, regression_mode,
                                                 REGRESSION_MODES, usable_readout)
from finger_synth.learn.ridge_readout import learned_blend
from finger_synth.motion.finger_angles import joint_names as default_joint_names
from finger_synth.motion.sides import hand_sides
from finger_synth.sensor.kinect import JOINT_INDEX, SNAKE_NAMES
from finger_synth.synthesis.body import (begin_bodies, BodySynthesizer, HandPipeline, Notice,
                                         NoticeKind, shared_estimates)
from finger_synth.synthesis.easing import OutputShaper, ShaperConfig
from finger_synth.synthesis.gathering import FrameAssembler, StampedTransform

import numpy as np


def required_tf_joints(spec: HandFeatureSpec, sides: Iterable[str]) -> frozenset:
    """
    Snake (TF) joint names a frame needs for the hand features of ``sides``.

    Taken from the model's feature specification, so that the frames the node waits for are
    exactly the joints the features are computed from.
    """
    return frozenset(SNAKE_NAMES[JOINT_INDEX[name]] for name in spec.required_joints(sides))


@dataclasses.dataclass
class SynthesisConfig:
    """
    Node behaviour that is not the model; every field is a node parameter of the same name.

    Times in seconds. ``body_ids`` empty follows every body; ``joint_limits`` maps a joint name
    to (lower, upper) radians and clips the estimates (empty: no clipping). The estimator
    fields default to the evaluated read-out, :data:`~finger_synth.learn.readout_defaults.READOUT`
    (``estimator_regression`` a word of ``REGRESSION_MODES``); a hand whose model has no ridge
    read-out runs with ``readout_blend`` 0, and ``readout_blend`` -1 (the default) runs the share
    training learned for each hand (``FingerSynthesizer.notes`` says what a model lacks).
    """

    hands: str = 'both'
    body_ids: tuple = ()
    max_bodies: int = 6
    sensor_frame: str = 'kinect_sensor'
    frame_prefix: str = ''
    estimator_output: str = READOUT['output']
    estimator_regression: str = regression_mode(READOUT['regression'])
    switch_smoothing: float = READOUT['smoothing']
    follow_time: float = READOUT['follow_time']
    follow_feedforward: float = READOUT['follow_feedforward']
    readout_blend: float = READOUT['readout_blend']
    shaper: ShaperConfig = dataclasses.field(default_factory=ShaperConfig)
    incomplete_wait: float = 0.05
    lost_timeout: float = 0.25
    drop_timeout: float = 3.0
    restart_jump: float = 1.0
    joint_limits: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        hand_sides(self.hands)  # refuses anything but 'left', 'right' or 'both'
        if self.estimator_output not in OUTPUT_MODES:
            raise ValueError(f'estimator_output must be one of {OUTPUT_MODES}, got '
                             f"'{self.estimator_output}'")
        if self.estimator_regression not in REGRESSION_MODES:
            raise ValueError(f'estimator_regression must be one of {tuple(REGRESSION_MODES)}, '
                             f"got '{self.estimator_regression}'")
        if not self.switch_smoothing >= 0:
            raise ValueError(f'switch_smoothing must be >= 0 frames, got {self.switch_smoothing}')
        if not self.follow_time >= 0:
            raise ValueError(f'follow_time must be >= 0 frames, got {self.follow_time}')
        if not (0 <= self.readout_blend <= 1 or self.readout_blend == LEARNED_BLEND):
            raise ValueError(f'readout_blend must be in [0, 1] or {LEARNED_BLEND:g} (the share '
                             f'the model learned), got {self.readout_blend}')
        if not 0 <= self.follow_feedforward <= 1:
            raise ValueError(f'follow_feedforward must be in [0, 1], got '
                             f'{self.follow_feedforward}')
        for name in ('incomplete_wait', 'lost_timeout', 'drop_timeout', 'restart_jump'):
            if not getattr(self, name) > 0:
                raise ValueError(f'{name} must be > 0 s, got {getattr(self, name)!r}')
        if self.drop_timeout < self.lost_timeout:
            raise ValueError(f'drop_timeout ({self.drop_timeout} s) must not be shorter than '
                             f'lost_timeout ({self.lost_timeout} s)')
        if self.max_bodies < 1:
            raise ValueError(f'max_bodies must be >= 1, got {self.max_bodies}')
        self.body_ids = tuple(int(b) for b in self.body_ids)
        if any(b < 0 for b in self.body_ids):  # no frame name carries one: nothing followed
            raise ValueError(f'body_ids must be ids >= 0, got {list(self.body_ids)}')

    @property
    def sides(self) -> tuple:
        """Hands to synthesise, in publishing order."""
        return hand_sides(self.hands)


@dataclasses.dataclass
class Step:
    """
    What one call produced: results to publish (in order) and notices to log.

    ``deliver``, when given, is called with each result as it is added, before the next
    body's output is shaped (:meth:`FingerSynthesizer.process`).
    """

    results: list = dataclasses.field(default_factory=list)
    notices: list = dataclasses.field(default_factory=list)
    deliver: Callable | None = None

    def add_result(self, result) -> None:
        """Append a BodyResult and hand it to ``deliver``."""
        self.results.append(result)
        if self.deliver is not None:
            self.deliver(result)


class FingerSynthesizer:
    """
    Finger poses for every tracked body from TF transforms, with a FingerModel.

    Parameters
    ----------
    model : FingerModel
        Must hold an HHMM for every side in ``config.hands``.
    config : SynthesisConfig

    """

    def __init__(self, model, config: SynthesisConfig | None = None):
        self.model = model
        self.config = config or SynthesisConfig()
        missing = [side for side in self.config.sides if side not in model.hands]
        if missing:
            raise ValueError(f'hands={self.config.hands!r} but the model has no '
                             f'{" and ".join(missing)} hand (it has {sorted(model.hands)})')
        for side in self.config.sides:
            self._check_joint_names(side)
        options = {'output': self.config.estimator_output,
                   'regression': REGRESSION_MODES[self.config.estimator_regression],
                   'smoothing': self.config.switch_smoothing,
                   'follow_time': self.config.follow_time,
                   'follow_feedforward': self.config.follow_feedforward,
                   'readout_blend': self.config.readout_blend}
        self.estimator_options, self.notes = {}, []
        for side in self.config.sides:
            self.estimator_options[side], note = usable_readout(model.hands[side], options)
            if note:
                self.notes.append(f'{side} hand: {note}')
        self.feature_spec = HandFeatureSpec.from_dict(model.feature_spec)
        self.assembler = FrameAssembler(self.config.sensor_frame, self.config.frame_prefix,
                                        required_tf_joints(self.feature_spec,
                                                           self.config.sides),
                                        self.config.body_ids)
        self.bodies: dict[int, BodySynthesizer] = {}

    def readout_shares(self) -> dict:
        """
        Return each hand's ridge share as its estimators run it (for the start-up log).

        ``{side: (share, how)}``: the share in [0, 1] and ``'learned'`` when it is the one
        training learned (``readout_blend`` -1), else ``'readout_blend'``.
        """
        shares = {}
        for side in self.config.sides:
            blend = self.estimator_options[side]['readout_blend']
            if blend == LEARNED_BLEND:
                shares[side] = (learned_blend(self.model.hands[side]), 'learned')
            else:
                shares[side] = (float(blend), 'readout_blend')
        return shares

    def joint_names(self, side: str) -> list:
        """URDF joint names of one hand, in output order."""
        names = getattr(self.model, 'joint_names', None) or {}
        return list(names.get(side) or default_joint_names(side))

    def _check_joint_names(self, side: str) -> None:
        # Checked once here: a wrong list would otherwise fail on every frame of every body.
        names = self.joint_names(side)
        width = getattr(self.model.hands[side], 'n_finger_features_', len(names))
        if (len(names) != width or len(set(names)) != len(names)
                or not all(isinstance(n, str) and n for n in names)):
            raise ValueError(f'joint_names[{side!r}]: expected {width} distinct names, one per '
                             f'finger output of the model, got {names!r:.200}')

    def process(self, transforms: Iterable[StampedTransform], receive_ns: int,
                deliver: Callable | None = None) -> Step:
        """
        Take one TF message's transforms, arrived at node-clock ``receive_ns``.

        ``deliver(result)`` is called with each body's result as soon as it is ready (the node
        publishes it then): with several bodies in one message their estimators run as one
        array step, and then a body's answer does not wait for the shaping of the bodies after
        it. The returned Step holds them all too.
        """
        step = Step(deliver=deliver)
        if receive_ns <= 0:
            # A ROS clock on simulated time reads 0 until its first /clock: a body first seen
            # 'at 0' would be unseen for decades at the next tick, and dropped.
            step.notices.append(Notice(NoticeKind.NO_CLOCK, -1, receive_ns,
                                       'the node clock reads 0 (use_sim_time before the first '
                                       '/clock?): TF skipped until it runs'))
            return step
        try:
            frames = self.assembler.add(transforms, receive_ns)
        except ValueError as error:
            step.notices.append(Notice(NoticeKind.BAD_INPUT, -1, receive_ns, str(error)))
            return step
        if self.assembler.foreign_parents:
            parents = ', '.join(f"'{p}' ({n})" for p, n in
                                sorted(self.assembler.foreign_parents.items()))
            self.assembler.foreign_parents.clear()
            step.notices.append(Notice(NoticeKind.BAD_INPUT, -1, receive_ns,
                                       f'joint frames under {parents} ignored: the skeleton '
                                       'is expected under sensor_frame '
                                       f"'{self.config.sensor_frame}'"))
        self._run(frames, receive_ns, step)
        return step

    def tick(self, now_ns: int, deliver: Callable | None = None) -> Step:
        """
        Handle quiet bodies at node-clock ``now_ns``: flush, fall back, drop.

        ``deliver`` as in :meth:`process`: called with each result as it is ready.
        """
        step = Step(deliver=deliver)
        if now_ns <= 0:  # no clock yet (see process): nothing can have gone quiet
            return step
        wait_ns = int(round(self.config.incomplete_wait * 1e9))
        for body_id, since in self.assembler.quiet_bodies(now_ns, wait_ns):
            try:
                frames = self.assembler.flush(body_id)
            except ValueError as error:
                step.notices.append(Notice(NoticeKind.BAD_INPUT, body_id, now_ns, str(error)))
                continue
            self._run(frames, since, step)
        lost_ns, drop_ns = self._timeouts_ns()
        for body_id, body in list(self.bodies.items()):
            quiet_ns = now_ns - body.last_receive_ns
            quiet = quiet_ns * 1e-9
            if quiet_ns >= drop_ns:
                del self.bodies[body_id]
                step.notices.append(Notice(NoticeKind.DROPPED, body_id, now_ns,
                                           f'not seen for {quiet:.2f} s: estimators dropped'))
            elif quiet_ns >= lost_ns:
                if not body.lost:
                    policy = self.config.shaper.fallback.value
                    step.notices.append(Notice(NoticeKind.LOST, body_id, now_ns,
                                               f'not seen for {quiet:.2f} s: fallback {policy}'))
                step.add_result(body.fall_back(now_ns))
        return step

    def next_tick_ns(self, now_ns: int, fallback_period_ns: int) -> int | None:
        """
        Return the node-clock ns from which :meth:`tick` has work, or None if it has none.

        The work: a waiting incomplete frame to flush, a body to declare lost or to drop, and,
        every ``fallback_period_ns`` from ``now_ns``, the fallback frame of a lost body. A node
        that ticks only then, rather than at the fallback rate throughout, produces the same
        frames (to its timer's accuracy) and saves the wake-ups of the healthy frames.
        """
        wait_ns = int(round(self.config.incomplete_wait * 1e9))
        lost_ns, drop_ns = self._timeouts_ns()
        due = [t for t in (self.assembler.next_quiet_ns(wait_ns),) if t is not None]
        for body in self.bodies.values():
            if body.lost:
                due.append(min(now_ns + fallback_period_ns, body.last_receive_ns + drop_ns))
            else:
                due.append(body.last_receive_ns + lost_ns)
        return min(due, default=None)

    def _timeouts_ns(self) -> tuple[int, int]:
        # Integers, so that tick and next_tick_ns agree to the nanosecond on when a body is due.
        return (int(round(self.config.lost_timeout * 1e9)),
                int(round(self.config.drop_timeout * 1e9)))

    def _run(self, frames: list, receive_ns: int, step: Step):
        """
        Run frames of several bodies as one step per batch of distinct bodies.

        The hands of a batch that share a model run their estimators as one array step
        (:func:`~finger_synth.synthesis.body.shared_estimates`); a body's second frame
        in one call starts the next batch, as it needs the first one's recursion. Results and
        notices come out in frame order, as frame by frame.
        """
        batch = []
        for frame in frames:
            if any(frame.body_id == f.body_id for f in batch):
                self._run_batch(batch, receive_ns, step)
                batch = []
            batch.append(frame)
        if batch:
            self._run_batch(batch, receive_ns, step)

    def _run_batch(self, frames: list, receive_ns: int, step: Step):
        started = []  # [body or None, StartedFrame or None, notices]
        for frame in frames:
            notices = []
            started.append([self._body(frame, notices), None, notices])
        # Stamp checks, then the features of all followed bodies in one geometry step.
        following = [(entry, frame) for entry, frame in zip(started, frames)
                     if entry[0] is not None]
        halves = begin_bodies([(entry[0], frame) for entry, frame in following], receive_ns)
        for (entry, _), (first_half, notices) in zip(following, halves):
            entry[1] = first_half
            entry[2].extend(notices)
        shared = {}
        if len(frames) > 1:
            shared = shared_estimates([(body, begun) for body, begun, _ in started
                                       if begun is not None])
        for body, begun, notices in started:
            if begun is not None:
                result, notices = body.finish(begun, notices, shared.get(body.body_id))
                step.add_result(result)
            step.notices.extend(notices)

    def _body(self, frame, notices: list) -> BodySynthesizer | None:
        """Return the frame's body, created on its first frame; None beyond ``max_bodies``."""
        body = self.bodies.get(frame.body_id)
        if body is None:
            if len(self.bodies) >= self.config.max_bodies:
                notices.append(Notice(NoticeKind.TOO_MANY_BODIES, frame.body_id,
                                      frame.stamp_ns,
                                      f'already following {len(self.bodies)} bodies '
                                      f'(max_bodies): body ignored'))
                return None
            body = self._new_body(frame.body_id)
            self.bodies[frame.body_id] = body
            notices.append(Notice(NoticeKind.NEW_BODY, frame.body_id, frame.stamp_ns,
                                  'estimators created'))
        return body

    def _new_body(self, body_id: int) -> BodySynthesizer:
        hands = {side: self._new_hand(side) for side in self.config.sides}
        features = BodyFeatureStream(self.config.sides, self.feature_spec)
        return BodySynthesizer(body_id, features, hands, restart_jump=self.config.restart_jump,
                               gap_reset=self.config.lost_timeout)

    def _new_hand(self, side: str) -> HandPipeline:
        names = self.joint_names(side)
        lower = upper = None
        limits = self.config.joint_limits
        if limits:
            lower = np.array([limits.get(n, (-np.inf, np.inf))[0] for n in names], dtype=float)
            upper = np.array([limits.get(n, (-np.inf, np.inf))[1] for n in names], dtype=float)
        estimator = self.model.estimator(side, **self.estimator_options[side])
        # The pose the EASE fallback heads for is the estimator's own (its output before the
        # first frame).
        relaxed = estimator.relaxed_pose
        if lower is not None:
            relaxed = np.clip(relaxed, lower, upper)
        return HandPipeline(side, estimator, OutputShaper(relaxed, self.config.shaper), names,
                            lower, upper)
