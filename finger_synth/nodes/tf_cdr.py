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
Read a serialised tf2_msgs/TFMessage straight into StampedTransforms.

rclpy's generic deserialisation builds a Python object per field (about a millisecond for the
25 transforms of one body on this machine), as much as a hand's estimator step. The node
therefore subscribes to ``/tf`` raw and reads the bytes here: plain little-endian CDR
(encapsulation 0x0001, what rmw_fastrtps and rmw_cyclonedds put on the wire for ROS types),
alignment relative to the end of the 4-byte encapsulation header. Anything else (another
encapsulation, a truncated or inconsistent buffer) raises ValueError so that the caller can
fall back to rclpy's own deserialisation (:func:`read_tf` does both).

Layout, per upstream ``geometry_msgs/TransformStamped[] transforms``: uint32 count; then per
transform int32 sec, uint32 nanosec, string frame_id, string child_frame_id (uint32 length
including the NUL, bytes, NUL), then 7 float64 (translation x y z, rotation x y z w) aligned
to 8.
"""

import struct

from finger_synth.synthesis.gathering import StampedTransform
import numpy as np
from rclpy.serialization import deserialize_message
from tf2_msgs.msg import TFMessage

CDR_LE = b'\x00\x01'
_HEADER = 4
# Smallest transform on the wire: stamp 8, two empty strings 5 + 3 padding + 5, 56 of doubles.
_MIN_TRANSFORM = 72
_UINT32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_DOUBLES = struct.Struct('<7d')


# Frame names repeat in every message: decoded once (a bounded table, so that a stream of
# made-up names cannot grow it without end).
_NAMES: dict = {}
_MAX_NAMES = 4096


def _string(data: bytes, offset: int) -> tuple[str, int]:
    offset += -(offset - _HEADER) % 4
    (length,) = _UINT32.unpack_from(data, offset)
    offset += 4
    end = offset + length
    if length < 1 or end > len(data) or data[end - 1] != 0:
        raise ValueError(f'TFMessage: bad string of length {length} at byte {offset - 4}')
    raw = data[offset:end - 1]
    name = _NAMES.get(raw)
    if name is None:
        name = raw.decode('utf-8')
        if len(_NAMES) < _MAX_NAMES:
            _NAMES[raw] = name
    return name, end


def parse_tf_message(data: bytes) -> list:
    """
    Return the transforms of one serialised TFMessage as StampedTransform (stamps in ns).

    Raises ValueError for anything that is not a little-endian CDR TFMessage.
    """
    data = bytes(data)
    if len(data) < _HEADER + 4 or data[:2] != CDR_LE:
        raise ValueError('TFMessage: not little-endian plain CDR')
    try:
        (count,) = _UINT32.unpack_from(data, _HEADER)
        if count > (len(data) - _HEADER - 4) // _MIN_TRANSFORM:
            raise ValueError(f'TFMessage: {count} transforms cannot fit in {len(data)} bytes')
        offset = _HEADER + 4
        heads = []
        values = []
        for _ in range(count):
            offset += -(offset - _HEADER) % 4
            sec, nanosec = _STAMP.unpack_from(data, offset)
            parent, offset = _string(data, offset + 8)
            child, offset = _string(data, offset)
            offset += -(offset - _HEADER) % 8
            values.extend(_DOUBLES.unpack_from(data, offset))
            offset += 56
            heads.append((sec * 1_000_000_000 + nanosec, parent, child))
    except struct.error as error:
        raise ValueError(f'TFMessage: truncated ({error})') from None
    except UnicodeDecodeError as error:
        raise ValueError(f'TFMessage: frame name is not UTF-8 ({error})') from None
    # One array for the message; each transform holds views of its row.
    rows = np.array(values, dtype=float).reshape(count, 7)
    return [StampedTransform(stamp, parent, child, row[:3], row[3:])
            for (stamp, parent, child), row in zip(heads, rows)]


def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time to integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(stamp_ns: int, stamp):
    """Fill builtin_interfaces/Time ``stamp`` from integer nanoseconds; returns it."""
    stamp.sec, stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return stamp


def transforms_from_message(msg: TFMessage) -> list:
    """Convert a TFMessage to the core's StampedTransform list (stamps in ns, numpy vectors)."""
    out = []
    for t in msg.transforms:
        tr = t.transform.translation
        q = t.transform.rotation
        out.append(StampedTransform(stamp_to_ns(t.header.stamp), t.header.frame_id,
                                    t.child_frame_id, np.array([tr.x, tr.y, tr.z]),
                                    np.array([q.x, q.y, q.z, q.w])))
    return out


def read_tf(data: bytes) -> list:
    """Return the StampedTransforms of a serialised TFMessage (fast path, then rclpy's)."""
    try:
        return parse_tf_message(data)
    except ValueError:
        return transforms_from_message(deserialize_message(data, TFMessage))
