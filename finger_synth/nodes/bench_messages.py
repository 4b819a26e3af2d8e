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
The latency benchmark's messages: its ``/tf`` and how it reads the answers, as bytes.

The bench's bodies wave side by side (:func:`bench_messages`, one TFMessage per frame or per
body); :class:`StampedBytes` holds one serialised and rewrites its stamps in place for each
send, and :func:`joint_state_stamp` reads an answer's header from its bytes, so that the
probe spends no Python message conversion inside what it times.
"""

import struct

from builtin_interfaces.msg import Time
from finger_synth.evaluation.synthetic import waving_frames
from finger_synth.nodes.skeleton_messages import transform_msg
from finger_synth.nodes.tf_cdr import ns_to_stamp
from finger_synth.sensor.tf_layout import skeleton_transforms
import numpy as np
from rclpy.serialization import serialize_message
from tf2_msgs.msg import TFMessage

TF_LAYOUTS = ('frame', 'body')  # one TFMessage per frame for all bodies, or per body
# A header stamp no real message carries: StampedBytes finds where the stamps are by it.
_SENTINEL_STAMP = (0x5A5A1234, 0x0BADF00D)
_STAMP = struct.Struct('<iI')
_CDR_LITTLE_ENDIAN = b'\x00\x01'


def _tf_messages(frames, stamp_ns, layout='frame'):
    """One TFMessage for all bodies (``layout`` 'frame') or one per body ('body')."""
    stamp = ns_to_stamp(stamp_ns, Time())
    out = []
    for frame in frames:
        if layout == 'body' or not out:
            msg = TFMessage()
            out.append(msg)
        msg.transforms.extend(transform_msg(*t, stamp) for t in skeleton_transforms(frame))
    return out


def bench_messages(n_bodies: int, n_frames: int, layout: str, start_ns: int = 0,
                   period_ns: int = 0) -> list:
    """Per frame, the TFMessages of the bench's bodies (waving, side by side) in ``layout``."""
    frames = [waving_frames(n_frames, body_id=b + 1, lateral=0.8 * b, seed=b)
              for b in range(n_bodies)]
    return [_tf_messages([body[i] for body in frames], start_ns + i * period_ns, layout)
            for i in range(n_frames)]


def serialized_bench_messages(n_bodies: int, n_frames: int, layout: str, start_ns: int,
                              period_ns: int) -> list:
    """Per frame, the serialised bytes of :func:`bench_messages` (what ``/tf`` carries)."""
    return [[bytes(serialize_message(m)) for m in messages]
            for messages in bench_messages(n_bodies, n_frames, layout, start_ns, period_ns)]


class StampedBytes:
    """
    A serialised TFMessage whose header stamps are rewritten in place for each send.

    The probe sends what a C++ sensor driver would: bytes handed to DDS at the stamp, with no
    conversion of 25 to 300 Python message objects in between (0.2 to 2 ms in rclpy) counted
    as the node's latency.
    """

    def __init__(self, msg):
        """Serialise ``msg`` (a TFMessage, its stamps overwritten) and find its stamps."""
        for transform in msg.transforms:
            transform.header.stamp.sec, transform.header.stamp.nanosec = _SENTINEL_STAMP
        data = bytes(serialize_message(msg))
        if data[:2] != _CDR_LITTLE_ENDIAN:
            raise RuntimeError(f'latency probe: expected little-endian CDR, got {data[:4]!r}')
        pattern = _STAMP.pack(*_SENTINEL_STAMP)
        offsets = []
        found = data.find(pattern)
        while found >= 0:
            offsets.append(found)
            found = data.find(pattern, found + len(pattern))
        if len(offsets) != len(msg.transforms):
            raise RuntimeError(f'latency probe: found {len(offsets)} stamps in a TFMessage '
                               f'of {len(msg.transforms)} transforms')
        self._buffer = bytearray(data)
        self._bytes = np.frombuffer(self._buffer, dtype=np.uint8)
        self._index = (np.asarray(offsets)[:, None] + np.arange(_STAMP.size)).ravel()

    def stamped(self, stamp_ns: int) -> bytes:
        """Return the message with every transform stamped ``stamp_ns`` (ns since the epoch)."""
        stamp = np.frombuffer(_STAMP.pack(*divmod(stamp_ns, 10**9)), dtype=np.uint8)
        self._bytes[self._index] = np.tile(stamp, self._index.size // _STAMP.size)
        return bytes(self._buffer)


def joint_state_stamp(data: bytes) -> tuple:
    """Return (stamp ns, frame_id) from a serialised sensor_msgs/JointState's header."""
    sec, nanosec, length = struct.unpack_from('<iII', data, 4)
    return sec * 10**9 + nanosec, data[16:16 + length - 1].decode()
