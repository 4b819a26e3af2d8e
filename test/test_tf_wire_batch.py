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
The layout shortcut of the TF path gives the frames the transform-by-transform path gives.

Messages are serialised by rclpy from the bridge's own conversion; each stream goes through
two assemblers, one fed :func:`read_transforms` (the node's path, arrays and cached layouts)
and one fed the same transforms as a plain list (the general path), and every frame they hand
on must be equal to the bit, whole bodies, split bodies, stray and duplicate joints alike.
"""

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from builtin_interfaces.msg import Time  # noqa: E402, I100
from finger_synth.evaluation.synthetic import waving_frames  # noqa: E402
from finger_synth.learn.features import HandFeatureSpec  # noqa: E402
from finger_synth.nodes.skeleton_messages import transform_msg  # noqa: E402
from finger_synth.nodes.tf_cdr import ns_to_stamp  # noqa: E402
from finger_synth.sensor.tf_layout import skeleton_transforms  # noqa: E402
from finger_synth.synthesis.gathering import FrameAssembler  # noqa: E402
from finger_synth.synthesis.synthesizer import required_tf_joints  # noqa: E402
from finger_synth.synthesis.tf_wire import read_transforms  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402

pytestmark = pytest.mark.ros

REQUIRED = required_tf_joints(HandFeatureSpec(), ('left', 'right'))
PERIOD_NS = 33_333_333


def serialised(transforms):
    msg = TFMessage()
    for parent, child, translation, rotation, stamp_ns in transforms:
        msg.transforms.append(transform_msg(parent, child, translation, rotation,
                                            ns_to_stamp(stamp_ns, Time())))
    return bytes(serialize_message(msg))


def body_transforms(frame, stamp_ns):
    return [(*t, stamp_ns) for t in skeleton_transforms(frame)]


def assert_same_frames(got, want):
    assert len(got) == len(want)
    for a, b in zip(got, want):
        assert (a.body_id, a.stamp_ns, a.complete, a.joints) == \
            (b.body_id, b.stamp_ns, b.complete, b.joints)
        assert a.frame.time == b.frame.time and a.frame.body_id == b.frame.body_id
        np.testing.assert_array_equal(a.frame.positions, b.frame.positions)
        np.testing.assert_array_equal(a.frame.orientations, b.frame.orientations)
        np.testing.assert_array_equal(a.frame.tracking, b.frame.tracking)


def run_both(messages, **assembler_options):
    """Return (frames handed on, flushes included; how many the shortcut built the long way)."""
    shortcut = FrameAssembler(required_joints=REQUIRED, **assembler_options)
    general = FrameAssembler(required_joints=REQUIRED, **assembler_options)
    long_way = []
    assemble = shortcut._assemble
    shortcut._assemble = lambda *args: long_way.append(args[0]) or assemble(*args)
    handed_on = 0
    for k, raw in enumerate(messages):
        batch = read_transforms(raw)
        got = shortcut.add(batch, k)
        want = general.add(list(batch), k)
        assert_same_frames(got, want)
        assert shortcut.foreign_parents == general.foreign_parents
        handed_on += len(got)
    for body_id in (1, 2, 3):
        flushed = shortcut.flush(body_id)
        assert_same_frames(flushed, general.flush(body_id))
        handed_on += len(flushed)
    return handed_on, len(long_way)


def test_whole_bodies_of_one_message_come_out_as_the_general_path_gives_them():
    bodies = [waving_frames(20, body_id=b, lateral=0.8 * b, seed=b) for b in (1, 2, 3)]
    messages = [serialised([t for body in bodies for t in body_transforms(body[i], i * PERIOD_NS)])
                for i in range(20)]
    assert run_both(messages) == (60, 0)  # every frame cut out of the arrays
    assert run_both(messages, body_ids=[2]) == (20, 0)


def test_split_stray_and_duplicate_joints_come_out_as_the_general_path_gives_them():
    rng = np.random.default_rng(4)
    one, two = waving_frames(8, body_id=1, seed=1), waving_frames(8, body_id=2, seed=2)
    three = waving_frames(8, body_id=3, seed=3)
    messages = []
    for i in range(8):
        stamp = i * PERIOD_NS
        first, second = body_transforms(one[i], stamp), body_transforms(two[i], stamp)
        cut = int(rng.integers(1, len(second)))
        # Body 1 whole, body 2 split over two messages; a finger link of another publisher.
        messages.append(serialised(first + second[:cut]
                                   + [('rh_palm', 'rh_index_proximal', [0, 0, 0.1],
                                       [0, 0, 0, 1], stamp)]))
        messages.append(serialised(second[cut:]))
        # The same stamp again (absorbed or passed on as a duplicate), a joint under a foreign
        # parent, and a body whose joints carry two stamps.
        messages.append(serialised(first[:3]))
        messages.append(serialised([('world', *first[0][1:])]))
        mixed = [(p, c, tr, q, stamp + (PERIOD_NS // 2 if j % 2 else 0))
                 for j, (p, c, tr, q, _) in enumerate(second)]
        messages.append(serialised(mixed))
        messages.append(serialised(first + first[:1]))  # a joint twice in one message
        messages.append(serialised(body_transforms(three[i], stamp)))  # whole: the shortcut
    handed_on, long_way = run_both(messages)
    assert handed_on - long_way == 8  # body 3's frames cut out of the arrays, the rest not


def test_layouts_are_reused_only_for_the_same_names():
    frame = waving_frames(2, body_id=1)
    a = read_transforms(serialised(body_transforms(frame[0], 0)))
    b = read_transforms(serialised(body_transforms(frame[1], PERIOD_NS)))
    assert a.layout is b.layout and b.stamps_ns[0] == PERIOD_NS
    assert not np.array_equal(a.values, b.values)
    # Same length, one name different: another layout, and the name read as it is.
    other = [(p, c.replace('_1', '_7'), tr, q, s) for p, c, tr, q, s in
             body_transforms(frame[1], PERIOD_NS)]
    c = read_transforms(serialised(other))
    assert c.layout is not b.layout and c.layout.children[0].endswith('_7')
    np.testing.assert_array_equal(c.values, b.values)
