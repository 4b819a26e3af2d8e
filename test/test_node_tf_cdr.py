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
The fast TFMessage reader against rclpy's own serialisation, and on damaged bytes.

Serialised messages come from rclpy (the wire format the node receives); the reader must give
the same transforms, and for anything else raise ValueError and nothing else.
"""

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from finger_synth.synthesis.tf_wire import parse_tf_message  # noqa: E402, I100
from geometry_msgs.msg import TransformStamped  # noqa: E402, I100
from rclpy.serialization import serialize_message  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402

pytestmark = pytest.mark.ros

names = st.text(alphabet=st.characters(codec='utf-8', exclude_characters='\x00'), max_size=12)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
transforms = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 999_999_999), names,
                       names, st.lists(finite, min_size=7, max_size=7))


def build(items):
    msg = TFMessage()
    for sec, nanosec, parent, child, values in items:
        t = TransformStamped()
        t.header.stamp.sec, t.header.stamp.nanosec = sec, nanosec
        t.header.frame_id, t.child_frame_id = parent, child
        tr, q = t.transform.translation, t.transform.rotation
        tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w = values
        msg.transforms.append(t)
    return msg


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(transforms, max_size=6))
def test_reads_what_rclpy_writes(items):
    got = parse_tf_message(serialize_message(build(items)))
    assert len(got) == len(items)
    for transform, (sec, nanosec, parent, child, values) in zip(got, items):
        assert transform.stamp_ns == sec * 10**9 + nanosec
        assert (transform.parent, transform.child) == (parent, child)
        np.testing.assert_array_equal(np.concatenate([transform.translation,
                                                      transform.rotation]), values)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.lists(transforms, min_size=1, max_size=3), st.data())
def test_damaged_bytes_raise_value_error_only(items, data):
    raw = bytearray(serialize_message(build(items)))
    cut = data.draw(st.integers(0, len(raw)))
    flips = data.draw(st.lists(st.tuples(st.integers(0, len(raw) - 1), st.integers(0, 255)),
                               max_size=4))
    for position, value in flips:
        raw[position] = value
    try:
        parse_tf_message(bytes(raw[:cut]))
    except ValueError:
        pass


def test_other_encodings_and_absurd_counts_are_refused():
    raw = serialize_message(build([(1, 2, 'a', 'b', [0.0] * 7)]))
    with pytest.raises(ValueError, match='little-endian'):
        parse_tf_message(b'\x00\x00' + raw[2:])  # big-endian CDR
    with pytest.raises(ValueError, match='cannot fit'):
        parse_tf_message(raw[:4] + (10**6).to_bytes(4, 'little') + raw[8:])
    assert parse_tf_message(serialize_message(TFMessage())) == []
