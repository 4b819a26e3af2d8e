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
The synthesis node's output messages: one BodyResult as JointState and as a status.

The JointState goes out serialised: :class:`JointStateBytes` serialises a body's message once
(names and frame id never change for a body) and refills only the stamp and the positions per
frame. Building the Python message and having rclpy convert its 40 names on every publish
cost more than the rest of publishing.
"""

import struct

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from finger_synth.synthesis.status import status_fields, status_name
from finger_synth.synthesis.tf_wire import CDR_LE
import numpy as np
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

_STAMP = struct.Struct('<iI')
_STAMP_OFFSET = 4  # after the encapsulation header


def body_frame_id(body_id: int, prefix: str = '') -> str:
    """Return the JointState's ``header.frame_id`` of a body, its root frame."""
    return f'{prefix}spine_base_{body_id}'


class JointStateBytes:
    """
    One body's serialised JointState, made once and refilled per frame.

    Parameters
    ----------
    frame_id : str
        ``header.frame_id`` (:func:`body_frame_id`).
    names : list of str
        joint names, in the order of the positions.

    """

    def __init__(self, frame_id: str, names):
        template = JointState()
        template.header.frame_id = frame_id
        template.name = list(names)
        self._n = len(template.name)
        # Positions no name or padding can spell, to find where the middleware put them (the
        # serialised buffer may carry bytes past the message, so counting from its end fails).
        marker = np.pi + np.arange(self._n, dtype='<f8')
        template.position = marker.tolist()
        self._buffer = bytearray(serialize_message(template))
        self._positions = self._buffer.find(marker.tobytes())
        if self._buffer[:2] != CDR_LE or self._positions < 0 \
                or self._buffer.find(marker.tobytes(), self._positions + 1) >= 0:
            raise ValueError('JointState: the middleware does not serialise to plain '
                             'little-endian CDR')
        self.frame_id = frame_id
        self.names = list(template.name)

    def fill(self, stamp_ns: int, positions: np.ndarray) -> bytes:
        """
        Return the serialised message for one frame.

        Parameters
        ----------
        stamp_ns : int
            header stamp, integer nanoseconds.
        positions : np.ndarray, shape (n_names,)
            joint angles, radians.

        """
        values = np.ascontiguousarray(positions, dtype='<f8')
        if values.shape != (self._n,):
            raise ValueError(f'positions: expected shape ({self._n},), got {values.shape}')
        _STAMP.pack_into(self._buffer, _STAMP_OFFSET, *divmod(int(stamp_ns), 1_000_000_000))
        self._buffer[self._positions:self._positions + 8 * self._n] = values.tobytes()
        return bytes(self._buffer)


def status_message(result, latency_s: float) -> DiagnosticStatus:
    """Return the status of one body's result (keys in :mod:`finger_synth.synthesis.status`)."""
    level, message, values = status_fields(result, latency_s)
    status = DiagnosticStatus(level=bytes([level]), name=status_name(result.body_id),
                              message=message, hardware_id=f'body_{result.body_id}')
    status.values = [KeyValue(key=k, value=v) for k, v in values]
    return status


class BodyOutputs:
    """
    Per body, its JointStateBytes and (with ``per_body_topics``) its own publisher.

    A helper that takes the node (the tf2_ros_py way) rather than a part of it; body ids can
    be arbitrary (Kinect tracking ids), so :meth:`forget` drops what a lost body held.
    """

    def __init__(self, node, topic: str, qos, prefix: str = ''):
        self._node, self._topic, self._qos, self._prefix = node, topic, qos, prefix
        self._messages = {}
        self._publishers = {}

    def message(self, body_id: int, names) -> JointStateBytes:
        """Return the body's JointStateBytes, made on first use."""
        message = self._messages.get(body_id)
        if message is None:
            message = JointStateBytes(body_frame_id(body_id, self._prefix), names)
            self._messages[body_id] = message
        return message

    def publisher(self, body_id: int):
        """Return the body's own publisher on ``<topic>/body_<id>``, made on first use."""
        publisher = self._publishers.get(body_id)
        if publisher is None:
            publisher = self._node.create_publisher(JointState, f'{self._topic}/body_{body_id}',
                                                    self._qos)
            self._publishers[body_id] = publisher
        return publisher

    def forget(self, body_id: int):
        """Drop the body's message and destroy its publisher, if any."""
        self._messages.pop(body_id, None)
        publisher = self._publishers.pop(body_id, None)
        if publisher is not None:
            self._node.destroy_publisher(publisher)
