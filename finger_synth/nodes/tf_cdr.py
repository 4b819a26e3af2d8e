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
The node's side of TF messages: read raw ``/tf`` bytes, with rclpy as the fallback; stamps.

:func:`read_tf` reads a serialised TFMessage with :mod:`finger_synth.synthesis.tf_wire` (the
fast CDR reader) and falls back to rclpy's deserialisation for anything that reader refuses
(another encapsulation, a damaged buffer: then rclpy's own error is what the caller sees).
"""

from finger_synth.synthesis.gathering import StampedTransform
from finger_synth.synthesis.tf_wire import read_transforms
import numpy as np
from rclpy.serialization import deserialize_message
from tf2_msgs.msg import TFMessage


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


def read_tf(data: bytes):
    """Return the transforms of a serialised TFMessage (tf_wire.read_transforms, else rclpy)."""
    try:
        return read_transforms(data)
    except ValueError:
        return transforms_from_message(deserialize_message(data, TFMessage))
