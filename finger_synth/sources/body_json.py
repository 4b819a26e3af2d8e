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
The JSON skeleton message shared by the ``file`` and ``json_stream`` sources.

One message is one sensor frame with every body in it, as one JSON object on one line::

    {"t": 1234.5678,
     "bodies": [{"id": 1,
                 "joints": {"SpineBase": {"p": [0.01, -0.2, 2.1], "q": [0, 0, 0, 1],
                                          "s": "Tracked"},
                            "WristRight": {"p": [-0.3, 0.1, 1.9], "s": "Inferred"},
                            ...}}]}

Fields (Kinect v2 SDK conventions, camera space: x to the sensor's left, y up, z toward the
performer; metres):

- ``t``: sensor time in seconds (e.g. the SDK's ``RelativeTime`` / 1e7), optional; absent or
  null means the sender has no clock and the bridge stamps on receipt.
- ``bodies``: list of at most :data:`MAX_BODIES` bodies; ``id`` an integer in
  [0, :data:`MAX_BODY_ID`] (the sender's body slot, 1-based for Kinect v2 by convention).
- ``joints``: object keyed by Kinect v2 joint name (``JOINTS``, PascalCase as in the SDK's
  ``JointType``); a joint that is absent is not tracked.
- ``p``: position, 3 numbers, each within :data:`MAX_COORDINATE` metres.
- ``q``: absolute orientation quaternion ``[x, y, z, w]`` (SDK ``JointOrientation``),
  optional; all zeros (what the SDK reports for end joints) means none. Normalised on read.
- ``s``: tracking state ``"Tracked"``, ``"Inferred"`` or ``"NotTracked"`` (also 2, 1, 0, or
  the snake_case names); optional, default ``"Tracked"``.

A message is at most :data:`MAX_MESSAGE_BYTES` of UTF-8. Anything else (unknown keys aside,
which are ignored for forward compatibility) is malformed: :func:`parse_message` raises
:class:`BodyFormatError` naming the field.
"""

import json
import math

from finger_synth.sensor.kinect import JOINT_INDEX, JOINTS, SensorFrame, TrackingState

import numpy as np


MAX_MESSAGE_BYTES = 65507  # the largest UDP payload over IPv4
MAX_BODIES = 16
MAX_BODY_ID = 2 ** 31 - 1
MAX_COORDINATE = 50.0  # metres; a Kinect v2 sees 0.5 to 4.5 m
MAX_TIME = 1e12  # seconds; rejects garbage, accepts epoch times

STATE_NAMES = {
    'Tracked': TrackingState.TRACKED, 'Inferred': TrackingState.INFERRED,
    'NotTracked': TrackingState.NOT_TRACKED, 'tracked': TrackingState.TRACKED,
    'inferred': TrackingState.INFERRED, 'not_tracked': TrackingState.NOT_TRACKED,
}
_SDK_STATE = {TrackingState.TRACKED: 'Tracked', TrackingState.INFERRED: 'Inferred',
              TrackingState.NOT_TRACKED: 'NotTracked'}


class BodyFormatError(ValueError):
    """A malformed skeleton message; ``str()`` names the offending field."""


def _number(value, where: str, bound: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BodyFormatError(f'{where}: expected a number, got {type(value).__name__}')
    value = float(value)
    if not math.isfinite(value) or abs(value) > bound:
        raise BodyFormatError(f'{where}: {value!r} is not finite or exceeds {bound:g}')
    return value


def _vector(value, size: int, where: str, bound: float) -> np.ndarray:
    if not isinstance(value, list) or len(value) != size:
        raise BodyFormatError(f'{where}: expected a list of {size} numbers')
    return np.array([_number(v, f'{where}[{i}]', bound) for i, v in enumerate(value)])


def _state(value, where: str) -> int:
    if isinstance(value, str) and value in STATE_NAMES:
        return int(STATE_NAMES[value])
    if isinstance(value, int) and not isinstance(value, bool) and value in (0, 1, 2):
        return value
    raise BodyFormatError(f'{where}: unknown tracking state {str(value)[:40]!r}')


def parse_body(body, time: float, where: str = 'body') -> SensorFrame:
    """
    Parse one body object into a SensorFrame (camera space).

    Raises
    ------
    BodyFormatError
        naming the first bad field.

    """
    if not isinstance(body, dict):
        raise BodyFormatError(f'{where}: expected an object')
    body_id = body.get('id')
    if isinstance(body_id, bool) or not isinstance(body_id, int) or not (
            0 <= body_id <= MAX_BODY_ID):
        raise BodyFormatError(f'{where}.id: expected an integer in [0, {MAX_BODY_ID}]')
    joints = body.get('joints')
    if not isinstance(joints, dict):
        raise BodyFormatError(f'{where}.joints: expected an object keyed by joint name')
    n = len(JOINTS)
    positions = np.full((n, 3), np.nan)
    orientations = np.full((n, 4), np.nan)
    tracking = np.zeros(n, dtype=np.int8)
    for name, entry in joints.items():
        at = f'{where}.joints.{str(name)[:40]}'
        if name not in JOINT_INDEX:
            raise BodyFormatError(f'{at}: unknown joint name')
        if not isinstance(entry, dict):
            raise BodyFormatError(f'{at}: expected an object with "p", "q", "s"')
        j = JOINT_INDEX[name]
        state = _state(entry.get('s', 'Tracked'), f'{at}.s')
        if state == TrackingState.NOT_TRACKED:
            continue
        if 'p' not in entry:
            raise BodyFormatError(f'{at}.p: missing')
        p = _vector(entry['p'], 3, f'{at}.p', MAX_COORDINATE)
        positions[j] = p
        tracking[j] = state
        q = entry.get('q')
        if q is not None:
            q = _vector(q, 4, f'{at}.q', 2.0)
            norm = float(np.linalg.norm(q))
            if norm > 1e-6:
                if not 0.5 <= norm <= 1.5:
                    raise BodyFormatError(f'{at}.q: norm {norm:.3g} is not near 1')
                orientations[j] = q / norm
    return SensorFrame(time=time, positions=positions, orientations=orientations,
                       tracking=tracking, body_id=body_id)


def json_value(data: bytes):
    """
    Return the JSON value of ``data``, or raise BodyFormatError saying why it is none.

    Besides bad UTF-8 and bad JSON, json refuses an integer of more than 4,300 digits with a
    plain ValueError (Python's integer-conversion limit) and deep nesting with a
    RecursionError: both are malformed input here too.
    """
    try:
        return json.loads(data.decode('utf-8'))
    except RecursionError:
        raise BodyFormatError('not a JSON object: nested too deeply') from None
    except ValueError as error:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        if not isinstance(error, (UnicodeDecodeError, json.JSONDecodeError)):
            raise BodyFormatError('not a JSON object: a number of more than 4300 digits') \
                from None
        raise BodyFormatError(f'not a JSON object: {str(error)[:80]}') from None


def parse_message(data) -> list[SensorFrame]:
    """
    Parse one JSON message (str or bytes) into one SensorFrame per body.

    Returns
    -------
    list of SensorFrames; ``time`` NaN when the message has no ``t``.

    Raises
    ------
    BodyFormatError
        too long, not JSON, or a bad field (the message names it).

    """
    if isinstance(data, str):
        data = data.encode('utf-8', errors='replace')
    if len(data) > MAX_MESSAGE_BYTES:
        raise BodyFormatError(f'message of {len(data)} bytes exceeds {MAX_MESSAGE_BYTES}')
    message = json_value(data)
    if not isinstance(message, dict):
        raise BodyFormatError('not a JSON object')
    t = message.get('t')
    time = float('nan') if t is None else _number(t, 't', MAX_TIME)
    bodies = message.get('bodies')
    if not isinstance(bodies, list):
        raise BodyFormatError('bodies: expected a list')
    if len(bodies) > MAX_BODIES:
        raise BodyFormatError(f'bodies: {len(bodies)} bodies exceed {MAX_BODIES}')
    frames = [parse_body(b, time, f'bodies[{i}]') for i, b in enumerate(bodies)]
    ids = [f.body_id for f in frames]
    if len(set(ids)) != len(ids):
        raise BodyFormatError(f'bodies: repeated body id in {ids}')
    return frames


def body_object(frame: SensorFrame, precision: int = 5) -> dict:
    """Return the JSON-ready object of one SensorFrame (tracked and inferred joints only)."""
    joints = {}
    for j, name in enumerate(JOINTS):
        state = int(frame.tracking[j])
        p = np.asarray(frame.positions[j], dtype=float)
        if state == TrackingState.NOT_TRACKED or not np.isfinite(p).all():
            continue
        entry = {'p': [round(float(v), precision) for v in p],
                 's': _SDK_STATE[TrackingState(state)]}
        q = np.asarray(frame.orientations[j], dtype=float)
        if np.isfinite(q).all():
            entry['q'] = [round(float(v), precision + 2) for v in q]
        joints[name] = entry
    return {'id': int(frame.body_id), 'joints': joints}


def encode_message(frames: list[SensorFrame], time: float | None = None,
                   precision: int = 5) -> str:
    """
    Encode the bodies of one sensor frame as one JSON line (no trailing newline).

    Parameters
    ----------
    frames
        one SensorFrame per body, all of the same sensor frame.
    time
        the message's ``t``; by default the first frame's time (omitted when NaN).
    precision
        decimals of positions (orientations get two more).

    """
    if time is None and frames:
        time = float(frames[0].time)
    message = {}
    if time is not None and math.isfinite(time):
        message['t'] = round(float(time), 6)
    message['bodies'] = [body_object(f, precision) for f in frames]
    return json.dumps(message, separators=(',', ':'))
