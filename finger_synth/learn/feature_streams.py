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
Streaming hand features: h_t frame by frame, exactly the batch's rows.

The rows are those :func:`finger_synth.learn.features.hand_features` gives.

:class:`BodyFeatureStream` steps several hands of one body with one geometry step per frame,
:func:`update_body_streams` several bodies at once (one geometry step for all their hands),
:class:`HandFeatureStream` is the one-hand case. The arithmetic is the batch's
(:func:`~finger_synth.learn.features.rows_geometry` and
:class:`~finger_synth.learn.feature_history.FeatureHistory`), so training, evaluation and the
node agree to the bit.
"""

from finger_synth.learn.feature_history import FeatureHistory, step_histories
from finger_synth.learn.features import HandFeatureSpec, MIRROR, rows_geometry
from finger_synth.motion.sides import check_side
from finger_synth.sensor import kinect
import numpy as np


class BodyFeatureStream:
    """
    Streaming h_t of several hands of one body: one geometry step for all of them per frame.

    Row k of ``update(frame)`` is exactly what :func:`hand_features` gives for ``sides[k]``
    (the hands' joints are gathered as rows of one array and go through the same elementwise
    arithmetic; each hand keeps its own :class:`FeatureHistory`).

    Parameters
    ----------
    sides : sequence of str
        ``'left'`` and/or ``'right'``, in row order.
    spec : HandFeatureSpec, optional
        Defaults to ``HandFeatureSpec()``.

    """

    def __init__(self, sides, spec=None):
        """Create a stream with empty histories."""
        self.sides = tuple(sides)
        for side in self.sides:
            check_side(side)
        self.spec = HandFeatureSpec() if spec is None else spec
        self._needed = np.array([self.spec.joint_indices(side) for side in self.sides])
        mirrored = [side == 'left' and self.spec.mirror_left for side in self.sides]
        self._mirror = (np.array([MIRROR if m else np.ones(3) for m in mirrored])[:, None, :]
                        if any(mirrored) else None)
        self._rest = [np.asarray(self.spec.rest_wrist[side], float) for side in self.sides]
        self._weights = self.spec.weight_vector()
        self._histories = [FeatureHistory() for _ in self.sides]

    @property
    def n_features(self):
        """Return the number of columns of h_t."""
        return self.spec.n_features

    def reset(self):
        """Forget every hand's history (body size and velocities), e.g. for a new body."""
        for history in self._histories:
            history.reset()

    def update(self, frame):
        """
        Feed one SensorFrame; return h_t per hand, shape (len(sides), n_features).

        The frame needs ``time`` (s), ``positions (25, 3)`` and ``tracking (25,)``; a hand
        whose joints are missing gets a NaN row.
        """
        positions, tracking = self._gather(frame)
        geometry = rows_geometry(positions, tracking, self._mirror, self.spec)
        return _step_streams([self], [frame], geometry)[0]

    def _gather(self, frame):
        """Return the hands' joints of ``frame``: positions (K, J, 3), tracking (K, J)."""
        positions = np.asarray(frame.positions, float)
        tracking = np.asarray(frame.tracking)
        if positions.shape != (len(kinect.JOINTS), 3) or tracking.shape != positions.shape[:1]:
            raise ValueError(f'frame: expected positions (25, 3) and tracking (25,), got '
                             f'{positions.shape} and {tracking.shape}')
        return positions[self._needed], tracking[self._needed]


def update_body_streams(streams, frames):
    """
    Feed one frame to each of several BodyFeatureStreams; return each one's h_t.

    Streams that share one spec and their sides (the bodies a synthesis node follows) go
    through one geometry step for all their hands: its cost is in the number of numpy calls,
    not in the rows. The rows are exactly each stream's own :meth:`BodyFeatureStream.update`.

    Parameters
    ----------
    streams : sequence of BodyFeatureStream
        Distinct streams (one per body).
    frames : sequence of SensorFrame
        One frame per stream, as :meth:`BodyFeatureStream.update` takes it.

    Returns
    -------
    list of np.ndarray, each shape (len(sides), n_features)

    """
    if len(streams) < 2 or any(s.spec is not streams[0].spec or s.sides != streams[0].sides
                               for s in streams):
        return [stream.update(frame) for stream, frame in zip(streams, frames)]
    gathered = [stream._gather(frame) for stream, frame in zip(streams, frames)]
    mirror = streams[0]._mirror
    if mirror is not None:
        mirror = np.concatenate([mirror] * len(streams))
    geometry = rows_geometry(np.concatenate([g[0] for g in gathered]),
                             np.concatenate([g[1] for g in gathered]), mirror, streams[0].spec)
    return _step_streams(streams, frames, geometry)


def _step_streams(streams, frames, geometry):
    """
    Advance the histories of streams of one spec and sides on their geometry rows.

    Row ``i * len(sides) + k`` of ``geometry`` is hand k of stream i. Returns each stream's
    (len(sides), n_features) h_t: NaN rows where the geometry is invalid, the valid rows
    through one :func:`step_histories` (exactly each history's own step).
    """
    first = streams[0]
    n_sides = len(first.sides)
    out = np.full((len(streams) * n_sides, first.spec.n_features), np.nan)
    valid = np.flatnonzero(geometry['valid'])
    if valid.size:
        times = np.repeat([float(frame.time) for frame in frames], n_sides)[valid]
        histories = [streams[row // n_sides]._histories[row % n_sides] for row in valid]
        rest = np.array([first._rest[row % n_sides] for row in valid])
        out[valid] = step_histories(histories, times, geometry['joints'][valid],
                                    geometry['directions'][valid],
                                    geometry['arm_length'][valid], rest,
                                    first.spec) * first._weights
    return [out[i * n_sides:(i + 1) * n_sides] for i in range(len(streams))]


class HandFeatureStream:
    """
    Streaming h_t of one hand: ``update(frame)`` gives exactly :func:`hand_features`'s row.

    Parameters
    ----------
    side : str
        ``'left'`` or ``'right'``.
    spec : HandFeatureSpec, optional
        Defaults to ``HandFeatureSpec()``.

    """

    def __init__(self, side, spec=None):
        """Create a stream with an empty history."""
        self._body = BodyFeatureStream((side,), spec)
        self.side = side
        self.spec = self._body.spec

    @property
    def n_features(self):
        """Return the number of columns of h_t."""
        return self.spec.n_features

    def reset(self):
        """Forget the history (body size and velocities), e.g. when a new body appears."""
        self._body.reset()

    def update(self, frame):
        """
        Feed one SensorFrame; return h_t, shape (n_features,), NaN when a joint is missing.

        The frame needs ``time`` (s), ``positions (25, 3)`` and ``tracking (25,)``.
        """
        return self._body.update(frame)[0]
