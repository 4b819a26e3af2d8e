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
Gather one body's joints for one sensor stamp out of a stream of TF transforms.

The bridge publishes every tracked body as frames ``<prefix><snake_joint>_<body_id>`` under a
sensor frame, all bodies of a sensor frame in one TFMessage. Other publishers share ``/tf``
(for example robot_state_publisher with the finger links), so anything that is not a body
frame is ignored. A frame may arrive whole (one message) or split over several messages, down
to one joint per message in any order (a tracker calling ``sendTransform`` once per joint):
the joints of one body and stamp gather until the joints the hand features need
(:meth:`HandFeatureSpec.required_joints`) are all present. An incomplete frame waits for the
rest of its stamp and is handed on as it is when a newer stamp of the same body arrives or the
body is flushed (the caller flushes it once no joint of it has come for ``incomplete_wait``,
:meth:`FrameAssembler.quiet_bodies`; the frame then yields NaN features and a held output).
Joints of a stamp already handed on complete that add to it (the joints the features do not
need, sent after the needed ones) are absorbed silently; a joint that arrives twice for one
stamp is passed on, so the caller sees the duplicate.

A message read as a :class:`TransformBatch` (arrays, and a :class:`TransformLayout` shared by
every message with the same frame names, as :mod:`finger_synth.synthesis.tf_wire` reads it) takes
a shortcut when each of its bodies arrives whole, at one stamp and with nothing waiting: which
rows belong to which body and joint is worked out once per layout, and each body's frame is
cut out of the message's arrays. Anything else goes the transform-by-transform way; both give
the same frames.
"""

import dataclasses
import functools
from typing import Iterable, NamedTuple

from finger_synth.sensor.kinect import SensorFrame, SNAKE_NAMES
from finger_synth.sensor.tf_layout import (frame_body_id, frame_from_joint_arrays,
                                           frame_from_transforms)

import numpy as np

_SNAKE_SET = frozenset(SNAKE_NAMES)
_SNAKE_INDEX = {name: j for j, name in enumerate(SNAKE_NAMES)}
_MAX_PLANS = 16  # layouts remembered per assembler (a publisher has one or a few)


class StampedTransform(NamedTuple):
    """
    One transform out of a TFMessage, in the core's own types.

    ``stamp_ns`` is the header stamp in integer nanoseconds (exact, so that the output can echo
    it), ``translation`` is (3,) metres and ``rotation`` (4,) an (x, y, z, w) quaternion.
    """

    stamp_ns: int
    parent: str
    child: str
    translation: np.ndarray
    rotation: np.ndarray


class TransformLayout:
    """
    The frame names of a TF message, in order: what messages of one publisher share.

    ``parents`` and ``children`` are tuples of str (one per transform). Compared by identity:
    a reader hands out the same layout object for every message with these names.
    """

    __slots__ = ('parents', 'children', '__weakref__')

    def __init__(self, parents: tuple, children: tuple):
        self.parents = tuple(parents)
        self.children = tuple(children)


class TransformBatch:
    """
    The transforms of one TF message as arrays; also a sequence of StampedTransform.

    ``stamps_ns`` (n,) int64 header stamps, ns; ``values`` (n, 7) float translation (m) and
    xyzw rotation per transform; ``layout`` the :class:`TransformLayout` of their names.
    """

    __slots__ = ('stamps_ns', 'values', 'layout')

    def __init__(self, stamps_ns: np.ndarray, values: np.ndarray, layout: TransformLayout):
        self.stamps_ns = stamps_ns
        self.values = values
        self.layout = layout

    def __len__(self) -> int:
        return len(self.layout.children)

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    def __getitem__(self, i: int) -> StampedTransform:
        if not -len(self) <= i < len(self):
            raise IndexError(i)
        row = self.values[i]
        return StampedTransform(int(self.stamps_ns[i]), self.layout.parents[i],
                                self.layout.children[i], row[:3], row[3:])


class _BodyRows(NamedTuple):
    """Where one body sits in a layout: its rows, their joints (ascending), joint names."""

    body_id: int
    rows: np.ndarray
    joint_index: np.ndarray
    joints: frozenset
    complete: bool


class _LayoutPlan(NamedTuple):
    """One layout read under one assembler's settings (None bodies: take the long way)."""

    bodies: tuple | None
    foreign: dict


@dataclasses.dataclass
class AssembledFrame:
    """
    One body's joints for one stamp, converted to a sensor frame.

    ``frame`` is the SensorFrame (``time`` = stamp in seconds, absent joints NaN and
    NOT_TRACKED, orientations all NaN: the synthesis reads positions only); ``complete``
    tells whether every required joint was present; ``joints`` is the set of snake joint
    names that were.
    """

    body_id: int
    stamp_ns: int
    frame: SensorFrame
    complete: bool
    joints: frozenset


# Every frame name comes back 30 times a second: parsed once, looked up afterwards (bounded,
# so that a stream of made-up names only evicts).
@functools.lru_cache(maxsize=4096)
def parse_body_frame(name: str, prefix: str = '') -> tuple[str, int] | None:
    """
    Split a TF frame name ``<prefix><snake_joint>_<body_id>`` into (snake_joint, body_id).

    Returns None for any frame that is not a body joint (wrong prefix, unknown joint, no
    body id in ASCII digits up to ``MAX_FRAME_BODY_ID``, :func:`frame_body_id`).
    """
    if not name.startswith(prefix):
        return None
    joint, sep, body = name[len(prefix):].rpartition('_')
    body_id = frame_body_id(body) if sep and joint in _SNAKE_SET else None
    return None if body_id is None else (joint, body_id)


class FrameAssembler:
    """
    Collect body frames from TF messages and emit one AssembledFrame per body and stamp.

    Parameters
    ----------
    sensor_frame : str
        Frame the bridge publishes the skeleton under.
    prefix : str
        Prefix in front of every joint frame name ('' for the bridge's default naming).
    required_joints : iterable of str
        Snake joint names a frame needs before it counts as complete.
    body_ids : iterable of int
        Bodies to follow; empty follows every body that appears.

    """

    def __init__(self, sensor_frame: str = 'kinect_sensor', prefix: str = '',
                 required_joints: Iterable[str] = (), body_ids: Iterable[int] = ()):
        self.sensor_frame = sensor_frame
        self.prefix = prefix
        self.required_joints = frozenset(required_joints)
        unknown = self.required_joints - _SNAKE_SET
        if unknown:
            raise ValueError(f'required_joints: unknown joint names {sorted(unknown)}')
        self.body_ids = frozenset(int(b) for b in body_ids)
        # parent frame -> how many joint frames came under it instead of sensor_frame
        self.foreign_parents: dict[str, int] = {}
        # body id -> (stamp_ns, {snake joint: StampedTransform})
        self._pending: dict[int, tuple[int, dict[str, StampedTransform]]] = {}
        # body id -> (stamp_ns, joint names seen) of the last frame handed on complete
        self._completed: dict[int, tuple[int, set]] = {}
        # body id -> arrival (caller's clock, ns) of the last joint of its waiting frame
        self._last_joint_ns: dict[int, int] = {}
        # TransformLayout -> _LayoutPlan, the most recently used few (layouts hash by identity)
        self._plan = functools.lru_cache(maxsize=_MAX_PLANS)(self._make_plan)

    def add(self, transforms: Iterable[StampedTransform],
            receive_ns: int = 0) -> list[AssembledFrame]:
        """
        Take the transforms of one TF message; return the frames that are now ready.

        ``receive_ns`` is the message's arrival on the caller's clock (for
        :meth:`quiet_bodies`). Frames come out in arrival order of their stamps per body;
        ordering checks (out of order, restarts) belong to the caller.
        """
        if isinstance(transforms, TransformBatch):
            ready = self._add_whole_bodies(transforms)
            if ready is not None:
                return ready
        groups: dict[tuple[int, int], dict[str, StampedTransform]] = {}
        for transform in transforms:
            parsed = self._body_joint(transform.parent, transform.child, self.foreign_parents)
            if parsed is not None:
                joint, body_id = parsed
                groups.setdefault((body_id, int(transform.stamp_ns)), {})[joint] = transform
        ready = []
        for (body_id, stamp_ns), joints in groups.items():
            completed = self._completed.get(body_id)
            if completed is not None and completed[0] == stamp_ns \
                    and completed[1].isdisjoint(joints):
                completed[1].update(joints)
                continue
            pending = self._pending.get(body_id)
            if pending is not None and pending[0] != stamp_ns:
                ready.append(self._assemble(body_id, *self._pending.pop(body_id)))
                pending = None
            if pending is None:
                pending = (stamp_ns, {})
                self._pending[body_id] = pending
            pending[1].update(joints)
            if self.required_joints <= pending[1].keys():
                ready.append(self._assemble(body_id, *self._pending.pop(body_id)))
                self._handed_on_complete(body_id, stamp_ns, pending[1])
            else:
                self._last_joint_ns[body_id] = int(receive_ns)
        return ready

    def _add_whole_bodies(self, batch: TransformBatch) -> list[AssembledFrame] | None:
        """Frames of a batch whose every body came whole; None when one did not."""
        plan = self._plan(batch.layout)
        if plan.bodies is None:
            return None
        stamps = []
        for body in plan.bodies:
            body_stamps = batch.stamps_ns[body.rows]
            stamp_ns = int(body_stamps[0])
            completed = self._completed.get(body.body_id)
            if (not body.complete or body.body_id in self._pending
                    or (completed is not None and completed[0] == stamp_ns)
                    or np.any(body_stamps != stamp_ns)):
                return None
            stamps.append(stamp_ns)
        for parent, count in plan.foreign.items():
            self.foreign_parents[parent] = self.foreign_parents.get(parent, 0) + count
        ready = []
        for body, stamp_ns in zip(plan.bodies, stamps):
            # Contiguous, as the long way stacks them: the same product, the same bits.
            translations = np.ascontiguousarray(batch.values[body.rows, :3])
            frame = frame_from_joint_arrays(body.joint_index, translations, body.body_id,
                                            stamp_ns * 1e-9)
            ready.append(AssembledFrame(body_id=body.body_id, stamp_ns=stamp_ns, frame=frame,
                                        complete=True, joints=body.joints))
            self._handed_on_complete(body.body_id, stamp_ns, body.joints)
        return ready

    def _body_joint(self, parent: str, child: str, foreign: dict) -> tuple[str, int] | None:
        """
        Return (snake joint, body id) of a transform this assembler follows, else None.

        A joint frame of a followed body under another parent than ``sensor_frame`` (not this
        bridge's layout, or a wrong sensor_frame parameter) is counted in ``foreign`` so that
        the caller can say so.
        """
        parsed = parse_body_frame(child, self.prefix)
        if parsed is None or (self.body_ids and parsed[1] not in self.body_ids):
            return None
        if parent != self.sensor_frame:
            foreign[parent] = foreign.get(parent, 0) + 1
            return None
        return parsed

    def _handed_on_complete(self, body_id: int, stamp_ns: int, joints) -> None:
        """Remember a frame handed on complete, for the joints that may follow it."""
        self._last_joint_ns.pop(body_id, None)
        self._completed[body_id] = (stamp_ns, set(joints))

    def _make_plan(self, layout: TransformLayout) -> _LayoutPlan:
        """Which rows of ``layout`` are which body's joints (``self._plan`` caches it)."""
        rows: dict[int, list] = {}
        foreign: dict[str, int] = {}
        duplicate = False
        for row, (parent, child) in enumerate(zip(layout.parents, layout.children)):
            parsed = self._body_joint(parent, child, foreign)
            if parsed is None:
                continue
            joints = rows.setdefault(parsed[1], {})
            duplicate |= parsed[0] in joints
            joints[parsed[0]] = row
        bodies = None
        if not duplicate:
            bodies = []
            for body_id, joints in rows.items():
                names = sorted(joints, key=_SNAKE_INDEX.__getitem__)
                bodies.append(_BodyRows(
                    body_id, np.array([joints[n] for n in names], dtype=int),
                    np.array([_SNAKE_INDEX[n] for n in names], dtype=int), frozenset(names),
                    self.required_joints <= joints.keys()))
            bodies = tuple(bodies)
        return _LayoutPlan(bodies, foreign)

    def quiet_bodies(self, now_ns: int, wait_ns: int) -> list[tuple[int, int]]:
        """
        Return (body id, last joint's arrival ns) of every waiting frame quiet for ``wait_ns``.

        A frame that keeps receiving joints keeps waiting, however long its message train is.
        """
        return [(body_id, last) for body_id, last in self._last_joint_ns.items()
                if now_ns - last >= wait_ns]

    def next_quiet_ns(self, wait_ns: int) -> int | None:
        """Return when the first waiting frame will have been quiet for ``wait_ns``, or None."""
        if not self._last_joint_ns:
            return None
        return min(self._last_joint_ns.values()) + wait_ns

    def flush(self, body_id: int) -> list[AssembledFrame]:
        """Emit the body's waiting incomplete frame, if any (call when the body goes quiet)."""
        self._completed.pop(body_id, None)
        self._last_joint_ns.pop(body_id, None)
        pending = self._pending.pop(body_id, None)
        return [] if pending is None else [self._assemble(body_id, *pending)]

    def pending_stamp(self, body_id: int) -> int | None:
        """Stamp (ns) of the body's waiting incomplete frame, or None."""
        pending = self._pending.get(body_id)
        return None if pending is None else pending[0]

    def _assemble(self, body_id: int, stamp_ns: int,
                  joints: dict[str, StampedTransform]) -> AssembledFrame:
        # Positions only: the hand features use nothing else, and converting the rotations
        # was a fifth of the gathering; a broken quaternion therefore never costs a joint.
        plain = [(t.parent, t.child, t.translation, None) for t in joints.values()]
        frame = frame_from_transforms(plain, body_id, self.sensor_frame, prefix=self.prefix,
                                      time=stamp_ns * 1e-9, with_orientations=False)
        return AssembledFrame(body_id=body_id, stamp_ns=stamp_ns, frame=frame,
                              complete=self.required_joints <= joints.keys(),
                              joints=frozenset(joints))
