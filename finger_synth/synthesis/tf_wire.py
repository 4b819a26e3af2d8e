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
Read a serialised tf2_msgs/TFMessage (its CDR bytes) straight into the core's transforms.

rclpy's generic deserialisation builds a Python object per field (about a millisecond for the
25 transforms of one body on this machine), as much as a hand's estimator step. The node
therefore subscribes to ``/tf`` raw and reads the bytes here: plain little-endian CDR
(encapsulation 0x0001, what rmw_fastrtps and rmw_cyclonedds put on the wire for ROS types),
alignment relative to the end of the 4-byte encapsulation header. Anything else (another
encapsulation, a truncated or inconsistent buffer) raises ValueError so that the caller can
fall back to rclpy's own deserialisation (:func:`finger_synth.nodes.tf_cdr.read_tf` does
both). Plain bytes in, arrays out: no ROS import here.

Layout, per upstream ``geometry_msgs/TransformStamped[] transforms``: uint32 count; then per
transform int32 sec, uint32 nanosec, string frame_id, string child_frame_id (uint32 length
including the NUL, bytes, NUL), then 7 float64 (translation x y z, rotation x y z w) aligned
to 8.

A publisher sends the same frame names in the same order message after message, and in CDR
the names and the count fix where every stamp and number lies. :func:`read_transforms`
therefore remembers the layouts it has read (a bounded table): a message of a known length
whose count, string lengths and name bytes equal a layout's is read with two array gathers,
and gets that layout's :class:`~finger_synth.synthesis.gathering.TransformLayout` object, so
that the assembler's per-layout work is done once too.
"""

from collections import OrderedDict
import struct
from typing import NamedTuple

from finger_synth.synthesis.gathering import (StampedTransform, TransformBatch,
                                              TransformLayout)
import numpy as np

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


def _string(data: bytes, offset: int) -> tuple[str, int, int]:
    """Return (name, offset past it, offset of its length field)."""
    offset += -(offset - _HEADER) % 4
    (length,) = _UINT32.unpack_from(data, offset)
    start = offset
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
    return name, end, start


class _Walk(NamedTuple):
    """Where the parts of one message lie (byte offsets), and its frame names."""

    parents: list
    children: list
    stamp_at: list  # offset of each transform's sec (nanosec follows)
    values_at: list  # offset of each transform's 7 float64s
    fixed: list  # ranges of the encapsulation, the count, and each string's length and bytes


def _walk(data: bytes) -> _Walk:
    """Read a message's structure transform by transform (ValueError if malformed)."""
    if len(data) < _HEADER + 4 or data[:2] != CDR_LE:
        raise ValueError('TFMessage: not little-endian plain CDR')
    try:
        (count,) = _UINT32.unpack_from(data, _HEADER)
        if count > (len(data) - _HEADER - 4) // _MIN_TRANSFORM:
            raise ValueError(f'TFMessage: {count} transforms cannot fit in {len(data)} bytes')
        offset = _HEADER + 4
        walk = _Walk([], [], [], [], [range(0, 2), range(_HEADER, offset)])
        for _ in range(count):
            offset += -(offset - _HEADER) % 4
            _STAMP.unpack_from(data, offset)
            walk.stamp_at.append(offset)
            parent, offset, start = _string(data, offset + 8)
            walk.fixed.append(range(start, offset))
            child, offset, start = _string(data, offset)
            walk.fixed.append(range(start, offset))
            offset += -(offset - _HEADER) % 8
            _DOUBLES.unpack_from(data, offset)
            walk.values_at.append(offset)
            offset += 56
            walk.parents.append(parent)
            walk.children.append(child)
    except struct.error as error:
        raise ValueError(f'TFMessage: truncated ({error})') from None
    except UnicodeDecodeError as error:
        raise ValueError(f'TFMessage: frame name is not UTF-8 ({error})') from None
    return walk


def _transforms(data: bytes, walk: _Walk) -> list:
    """Return the walked message's transforms as StampedTransform (one array per message)."""
    stamps = [_STAMP.unpack_from(data, at) for at in walk.stamp_at]
    rows = np.array([_DOUBLES.unpack_from(data, at) for at in walk.values_at],
                    dtype=float).reshape(len(stamps), 7)
    return [StampedTransform(sec * 1_000_000_000 + nanosec, parent, child, row[:3], row[3:])
            for (sec, nanosec), parent, child, row in zip(stamps, walk.parents, walk.children,
                                                          rows)]


class _WireLayout(NamedTuple):
    """Where a message's fixed bytes, stamps and numbers lie, for messages of its names."""

    names: TransformLayout
    fixed_index: np.ndarray  # (m,) byte offsets of the count, string lengths and names
    fixed_bytes: np.ndarray  # (m,) uint8, their values
    stamp_words: np.ndarray  # (n,) offset / 4 of each stamp's sec (nanosec follows)
    value_words: np.ndarray  # (n, 7) (offset - 4) / 8 of each transform's float64s


def _wire_layout(data: bytes, walk: _Walk) -> _WireLayout:
    fixed_index = np.fromiter((i for r in walk.fixed for i in r), dtype=np.intp)
    return _WireLayout(
        TransformLayout(tuple(walk.parents), tuple(walk.children)), fixed_index,
        np.frombuffer(data, dtype=np.uint8)[fixed_index].copy(),
        np.array(walk.stamp_at, dtype=np.intp) // 4,
        (np.array(walk.values_at, dtype=np.intp)[:, None] - _HEADER) // 8 + np.arange(7))


def _matches(layout: _WireLayout, data: bytes) -> bool:
    return np.array_equal(np.frombuffer(data, dtype=np.uint8)[layout.fixed_index],
                          layout.fixed_bytes)


# len(message) -> layouts of that length, most recently used last; bounded, so that a stream
# of made-up names only evicts.
_LAYOUTS: OrderedDict = OrderedDict()
_MAX_LAYOUTS = 32
# Fewer transforms than this are read directly, never remembered: for a message of one joint
# (a publisher sending a joint per message) the direct read takes 9 us, an array gather 14.
MIN_REMEMBERED = 3


def _remember(data: bytes, walk: _Walk) -> _WireLayout:
    layout = _wire_layout(data, walk)
    _LAYOUTS.setdefault(len(data), []).append(layout)
    if sum(len(v) for v in _LAYOUTS.values()) > _MAX_LAYOUTS:
        oldest = next(iter(_LAYOUTS))
        _LAYOUTS[oldest].pop(0)
        if not _LAYOUTS[oldest]:
            del _LAYOUTS[oldest]
    return layout


def read_transforms(data: bytes):
    """
    Return the transforms of one serialised TFMessage, in the cheaper form for its size.

    A TransformBatch (stamps in ns, arrays, the layout's TransformLayout) for a message of at
    least :data:`MIN_REMEMBERED` transforms, read with two gathers once its layout is known; a
    list of StampedTransform for a smaller one. Raises ValueError for anything that is not a
    little-endian CDR TFMessage.
    """
    data = bytes(data)
    layout = next((w for w in _LAYOUTS.get(len(data), ()) if _matches(w, data)), None)
    if layout is None:
        walk = _walk(data)
        if len(walk.children) < MIN_REMEMBERED:
            return _transforms(data, walk)
        layout = _remember(data, walk)
    _LAYOUTS.move_to_end(len(data))
    words = np.frombuffer(data, dtype='<u4', count=len(data) // 4)
    sec = words[layout.stamp_words].view('<i4').astype(np.int64)
    nanosec = words[layout.stamp_words + 1].astype(np.int64)
    numbers = np.frombuffer(data, dtype='<f8', offset=_HEADER, count=(len(data) - _HEADER) // 8)
    return TransformBatch(sec * 1_000_000_000 + nanosec, numbers[layout.value_words],
                          layout.names)


def parse_tf_message(data: bytes) -> list:
    """
    Return the transforms of one serialised TFMessage as StampedTransform (stamps in ns).

    Raises ValueError for anything that is not a little-endian CDR TFMessage.
    """
    return list(read_transforms(data))
