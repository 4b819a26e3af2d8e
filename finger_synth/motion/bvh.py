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
BVH motion files: the Skeleton and Motion containers, a vectorised reader and a writer.

Conventions (pinned by tests):

- A joint's rotation channels, in the order the file lists them, are *intrinsic* rotations:
  ``Zrotation Xrotation Yrotation`` is ``Rotation.from_euler('ZXY', [z, x, y], degrees=True)``,
  i.e. the matrix ``Rz @ Rx @ Ry`` applied to column vectors in the joint's frame.
- A joint's local translation is its OFFSET, except for the components it has position
  channels for: those replace the offset (the common reading of ROOT and of the 6-channel
  joints some exporters write).
- ``scale`` multiplies every OFFSET, End Site and position channel, so a Motion is in metres
  when the right scale is given (0.01 for centimetre files).
- The rest pose is the zero-rotation pose: every joint at its OFFSET, no rotation.
"""

import dataclasses
import io
import math
import os
import re
import warnings

import numpy as np
from scipy.spatial.transform import Rotation

_AXES = ('X', 'Y', 'Z')
# A MOTION line: the keyword alone on its line (any line-end convention).
_MOTION_RE = re.compile(rb'(?:^|(?<=[\r\n]))[ \t]*MOTION[ \t]*(?=\r|\n|$)')
_BREAK_RE = re.compile(rb'\r\n|\r|\n')
# Deeper nesting than any body needs would only exhaust the parser's recursion.
_MAX_DEPTH = 256
_CHANNEL_RE = re.compile(r'^([XYZ])(position|rotation)$', re.IGNORECASE)


class BVHError(ValueError):
    """A malformed BVH file; ``str()`` names the file and line, e.g. ``take.bvh:12: ...``."""

    def __init__(self, path, line, message):
        """Keep ``path`` (str) and ``line`` (1-based int, or None when not known)."""
        self.path = str(path)
        self.line = line
        self.message = message
        where = self.path if line is None else f'{self.path}:{line}'
        super().__init__(f'{where}: {message}')


def _normalise_channel(name):
    """Return the canonical spelling ('Xposition', 'Zrotation') or None if not a channel."""
    match = _CHANNEL_RE.match(name)
    if match is None:
        return None
    return match.group(1).upper() + match.group(2).lower()


@dataclasses.dataclass
class Skeleton:
    """
    The joint hierarchy of a BVH file (End Sites are not joints).

    Attributes
    ----------
    names : list[str]
        J joint names in file order.
    parents : np.ndarray, shape (J,), int
        Index of each joint's parent, -1 for the root; a parent precedes its children.
    offsets : np.ndarray, shape (J, 3)
        Joint offset from its parent in the parent's frame, metres.
    channels : list[tuple[str, ...]]
        Per joint, its BVH channel names in file order (e.g. ``('Zrotation', 'Xrotation',
        'Yrotation')``).
    end_sites : dict[int, np.ndarray of shape (3,)]
        Joint index -> End Site offset in that joint's frame, metres.

    """

    names: list
    parents: np.ndarray
    offsets: np.ndarray
    channels: list
    end_sites: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        """Coerce arrays and check that the fields agree in length."""
        self.names = list(self.names)
        self.parents = np.asarray(self.parents, dtype=int).reshape(-1)
        self.offsets = np.asarray(self.offsets, dtype=float)
        self.channels = [tuple(c) for c in self.channels]
        self.end_sites = {int(j): np.asarray(o, dtype=float).reshape(3)
                          for j, o in self.end_sites.items()}
        n_joints = len(self.names)
        if self.offsets.shape != (n_joints, 3):
            raise ValueError(f'offsets must have shape ({n_joints}, 3), got {self.offsets.shape}')
        if self.parents.shape != (n_joints,):
            raise ValueError(f'parents must have shape ({n_joints},), got {self.parents.shape}')
        if len(self.channels) != n_joints:
            raise ValueError(f'channels must list {n_joints} joints, got {len(self.channels)}')
        for j, parent in enumerate(self.parents):
            if not -1 <= parent < j:
                raise ValueError(f'joint {j} ({self.names[j]!r}) has parent {parent}: parents '
                                 'must precede their children')
        for j, chans in enumerate(self.channels):
            for chan in chans:
                if _normalise_channel(chan) != chan:
                    raise ValueError(f'joint {self.names[j]!r}: bad channel name {chan!r}')
            if len(set(chans)) != len(chans):
                raise ValueError(f'joint {self.names[j]!r}: repeated channel in {chans}')
        for j in self.end_sites:
            if not 0 <= j < n_joints:
                raise ValueError(f'end site attached to joint {j}, skeleton has {n_joints}')

    @property
    def n_joints(self):
        """Return the number of joints J."""
        return len(self.names)

    @property
    def n_channels(self):
        """Return the total number of channels C (columns of Motion.values)."""
        return sum(len(c) for c in self.channels)

    def channel_starts(self):
        """Return the first column of each joint's channels in Motion.values, (J,) int."""
        counts = np.array([len(c) for c in self.channels], dtype=int)
        return np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)

    def index(self, name):
        """Return the index of joint ``name``; KeyError naming it when absent."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f'no joint named {name!r} in the skeleton') from None

    def children(self, j):
        """Return the indices of the joints whose parent is ``j``, in file order."""
        return [int(i) for i in np.flatnonzero(self.parents == j)]

    def copy(self):
        """Return a deep copy."""
        return Skeleton(list(self.names), self.parents.copy(), self.offsets.copy(),
                        list(self.channels), {j: o.copy() for j, o in self.end_sites.items()})


@dataclasses.dataclass
class Motion:
    """
    A BVH take: a skeleton and its raw channel values per frame.

    Attributes
    ----------
    skeleton : Skeleton
    frame_time : float
        Seconds per frame (> 0).
    values : np.ndarray, shape (F, C)
        Raw channel values, positions in metres (after scale), rotations in degrees; columns
        are the joints in file order, each joint's channels in its own order.

    """

    skeleton: Skeleton
    frame_time: float
    values: np.ndarray

    def __post_init__(self):
        """Coerce values and check its shape against the skeleton."""
        self.values = np.asarray(self.values, dtype=float)
        n_channels = self.skeleton.n_channels
        if self.values.ndim != 2 or self.values.shape[1] != n_channels:
            raise ValueError(f'values must have shape (F, {n_channels}), got {self.values.shape}')
        self.frame_time = float(self.frame_time)
        if not (math.isfinite(self.frame_time) and self.frame_time > 0):
            raise ValueError(f'frame_time must be positive and finite, got {self.frame_time}')

    @property
    def n_frames(self):
        """Return the number of frames F."""
        return int(self.values.shape[0])

    @property
    def fps(self):
        """Return the frame rate, frames per second."""
        return 1.0 / self.frame_time

    @property
    def duration(self):
        """Return the time of the last frame, seconds (the first frame is at t = 0)."""
        return (self.n_frames - 1) * self.frame_time

    def times(self):
        """Return the time of each frame, (F,) seconds from the first."""
        return np.arange(self.n_frames) * self.frame_time

    def local_rotations(self):
        """
        Return each joint's rotation relative to its parent, (F, J, 4) quaternions xyzw.

        Joints without rotation channels get the identity.
        """
        skel = self.skeleton
        out = np.zeros((self.n_frames, skel.n_joints, 4))
        out[..., 3] = 1.0
        for j, start in enumerate(skel.channel_starts()):
            cols = [start + k for k, c in enumerate(skel.channels[j]) if c.endswith('rotation')]
            if not cols or self.n_frames == 0:
                continue
            axes = ''.join(skel.channels[j][c - start][0] for c in cols)
            out[:, j] = Rotation.from_euler(axes, self.values[:, cols], degrees=True).as_quat()
        return out

    def local_translations(self):
        """
        Return each joint's translation from its parent, (F, J, 3) metres.

        The OFFSET, with the components that have position channels taken from them.
        """
        skel = self.skeleton
        out = np.repeat(skel.offsets[None], self.n_frames, axis=0)
        for j, start in enumerate(skel.channel_starts()):
            for k, chan in enumerate(skel.channels[j]):
                if chan.endswith('position'):
                    out[:, j, _AXES.index(chan[0])] = self.values[:, start + k]
        return out

    def root_positions(self):
        """Return the root joint's translation per frame, (F, 3) metres."""
        return self.local_translations()[:, 0]

    @classmethod
    def from_local(cls, skeleton, frame_time, rotations, root_positions, order='ZXY'):
        """
        Build a Motion from local joint rotations and root positions.

        Parameters
        ----------
        skeleton : Skeleton
            Names, parents, offsets and End Sites are kept; its channels are replaced by the
            standard layout: the root gets ``Xposition Yposition Zposition`` followed by the
            rotations in ``order``, every other joint the rotations in ``order``.
        frame_time : float
            Seconds per frame.
        rotations : array_like, shape (F, J, 4)
            Local rotations, quaternions xyzw (need not be normalised).
        root_positions : array_like, shape (F, 3)
            Root translation, metres.
        order : str
            Three distinct letters of XYZ: the channel order (intrinsic) of every joint.

        """
        order = str(order).upper()
        if len(order) != 3 or set(order) != set(_AXES):
            raise ValueError(f'order must be a permutation of XYZ, got {order!r}')
        rotations = np.asarray(rotations, dtype=float)
        root_positions = np.asarray(root_positions, dtype=float)
        n_joints = skeleton.n_joints
        if rotations.ndim != 3 or rotations.shape[1:] != (n_joints, 4):
            raise ValueError(f'rotations must have shape (F, {n_joints}, 4), '
                             f'got {rotations.shape}')
        n_frames = rotations.shape[0]
        if root_positions.shape != (n_frames, 3):
            raise ValueError(f'root_positions must have shape ({n_frames}, 3), '
                             f'got {root_positions.shape}')
        rot_channels = tuple(f'{a}rotation' for a in order)
        channels = [('Xposition', 'Yposition', 'Zposition') + rot_channels]
        channels += [rot_channels] * (n_joints - 1)
        skel = Skeleton(list(skeleton.names), skeleton.parents.copy(), skeleton.offsets.copy(),
                        channels, {j: o.copy() for j, o in skeleton.end_sites.items()})
        if n_frames == 0:
            return cls(skel, frame_time, np.zeros((0, skel.n_channels)))
        eulers = quaternions_to_euler(rotations, order)
        values = np.concatenate([root_positions, eulers.reshape(n_frames, -1)], axis=1)
        return cls(skel, frame_time, values)


def quaternions_to_euler(quats, order):
    """
    Convert quaternions to intrinsic Euler angles continuous along axis 0.

    Parameters
    ----------
    quats : array_like, shape (F, ..., 4)
        Quaternions xyzw; axis 0 is time.
    order : str
        Intrinsic axis order, e.g. 'ZXY'.

    Returns
    -------
    np.ndarray, shape (..., 3)
        Degrees; each angle unwrapped along the first axis so that consecutive frames do not
        jump by 360.

    """
    quats = np.asarray(quats, dtype=float)
    flat = quats.reshape(-1, 4)
    if flat.shape[0] == 0:
        return np.zeros(quats.shape[:-1] + (3,))
    with warnings.catch_warnings():
        # Gimbal lock is not an error here: the angles still reproduce the rotation.
        warnings.simplefilter('ignore', UserWarning)
        eulers = Rotation.from_quat(flat).as_euler(order.upper(), degrees=True)
    eulers = eulers.reshape(quats.shape[:-1] + (3,))
    # Adding 0.0 turns -0.0 into 0.0, which reads better in a written file.
    return np.unwrap(eulers, period=360.0, axis=0) + 0.0


class _Tokens:
    """Whitespace tokens of the HIERARCHY part, each with its 1-based line number."""

    def __init__(self, path, lines):
        self.path = path
        self.items = [(tok, i + 1) for i, text in enumerate(lines) for tok in text.split()]
        self.pos = 0
        self.last_line = len(lines)

    def peek(self):
        return self.items[self.pos][0] if self.pos < len(self.items) else None

    def line(self):
        if self.pos < len(self.items):
            return self.items[self.pos][1]
        return self.last_line

    def take(self, what):
        if self.pos >= len(self.items):
            raise BVHError(self.path, self.last_line,
                           f'unexpected end of HIERARCHY, expected {what}')
        tok, _ = self.items[self.pos]
        self.pos += 1
        return tok

    def expect(self, word):
        line = self.line()
        tok = self.take(repr(word))
        if tok != word:
            raise BVHError(self.path, line, f'expected {word!r}, got {tok!r}')

    def number(self, what):
        line = self.line()
        tok = self.take(what)
        try:
            value = float(tok)
        except ValueError:
            raise BVHError(self.path, line, f'{what}: {tok!r} is not a number') from None
        if not math.isfinite(value):
            raise BVHError(self.path, line, f'{what}: {tok!r} is not finite')
        return value

    def integer(self, what):
        line = self.line()
        tok = self.take(what)
        try:
            return int(tok)
        except ValueError:
            raise BVHError(self.path, line, f'{what}: {tok!r} is not an integer') from None


def _parse_hierarchy(path, lines, scale):
    """Parse the HIERARCHY lines into a Skeleton (offsets scaled)."""
    toks = _Tokens(path, lines)
    toks.expect('HIERARCHY')
    names, parents, offsets, channels, end_sites = [], [], [], [], {}

    def offset(what):
        toks.expect('OFFSET')
        line = toks.line()
        values = [toks.number(f'{what} OFFSET') * scale for _ in range(3)]
        if not all(math.isfinite(v) for v in values):
            raise BVHError(path, line, f'{what} OFFSET overflows after scale {scale}')
        return values

    def joint(parent, depth):
        line = toks.line()
        if depth > _MAX_DEPTH:
            raise BVHError(path, line, f'joints nested deeper than {_MAX_DEPTH}')
        name = toks.take('joint name')
        if name in ('{', '}'):
            raise BVHError(path, line, f'expected a joint name, got {name!r}')
        if name in names:
            raise BVHError(path, line, f'joint name {name!r} is used twice')
        toks.expect('{')
        j = len(names)
        names.append(name)
        parents.append(parent)
        offsets.append(offset(f'joint {name!r}'))
        toks.expect('CHANNELS')
        line = toks.line()
        count = toks.integer(f'joint {name!r} CHANNELS count')
        if not 0 <= count <= 6:
            raise BVHError(path, line, f'joint {name!r}: {count} channels, expected 0 to 6')
        chans = []
        for _ in range(count):
            line = toks.line()
            tok = toks.take(f'joint {name!r} channel name')
            chan = _normalise_channel(tok)
            if chan is None:
                raise BVHError(path, line, f'joint {name!r}: {tok!r} is not a channel name')
            if chan in chans:
                raise BVHError(path, line, f'joint {name!r}: channel {chan} repeated')
            chans.append(chan)
        channels.append(tuple(chans))
        while True:
            line = toks.line()
            tok = toks.take(f"'}}' closing joint {name!r}")
            if tok == '}':
                return
            if tok == 'JOINT':
                joint(j, depth + 1)
            elif tok.lower() == 'end':
                # Some exporters write 'End site' or 'END SITE'.
                site_line = toks.line()
                site = toks.take("'Site'")
                if site.lower() != 'site':
                    raise BVHError(path, site_line, f"expected 'Site' after 'End', got {site!r}")
                if j in end_sites:
                    raise BVHError(path, line, f'joint {name!r} has two End Sites')
                toks.expect('{')
                end_sites[j] = offset(f'End Site of {name!r}')
                toks.expect('}')
            else:
                raise BVHError(path, line, f"in joint {name!r}: expected JOINT, End Site or '}}', "
                               f'got {tok!r}')

    toks.expect('ROOT')
    joint(-1, 0)
    if toks.peek() is not None:
        tok, line = toks.items[toks.pos]
        if tok == 'ROOT':
            raise BVHError(path, line, 'more than one ROOT is not supported')
        raise BVHError(path, line, f'unexpected {tok!r} after the ROOT joint closed '
                       '(unbalanced braces?)')
    return Skeleton(names, np.array(parents, dtype=int), np.array(offsets, dtype=float),
                    channels, {j: np.array(o) for j, o in end_sites.items()})


def _header_value(path, line_no, text, key):
    """Return the number after ``key:`` on a MOTION header line."""
    if not text.strip().lower().startswith(key.lower()):
        raise BVHError(path, line_no, f'expected {key!r}, got {text.strip()[:40]!r}')
    rest = text.strip()[len(key):].strip()
    if rest.startswith(':'):
        rest = rest[1:].strip()
    return rest


def _diagnose_rows(path, lines, first_line, n_frames, n_channels):
    """Find the first bad MOTION line (slow; only called once the fast parse failed)."""
    rows, next_line = 0, first_line
    for i, text in enumerate(lines):
        fields = text.split()
        if not fields:
            continue
        line_no = first_line + i
        next_line = line_no + 1
        if rows == n_frames:
            raise BVHError(path, line_no, f'more frame lines than Frames: {n_frames}')
        if len(fields) != n_channels:
            raise BVHError(path, line_no, f'expected {n_channels} values, got {len(fields)}')
        for k, field in enumerate(fields):
            try:
                value = float(field)
            except ValueError:
                raise BVHError(path, line_no,
                               f'value {k + 1}: {field!r} is not a number') from None
            if not math.isfinite(value):
                raise BVHError(path, line_no, f'value {k + 1}: {field!r} is not finite')
        rows += 1
    if rows < n_frames:
        raise BVHError(path, next_line,
                       f'MOTION block truncated: Frames: {n_frames}, found {rows} frame lines')
    raise BVHError(path, first_line, 'unreadable MOTION block')


def _row_line(data, first_line, row):
    """Return the line number of frame ``row`` (0-based) in the frame lines ``data``."""
    seen = -1
    for i, text in enumerate(data.split('\n')):
        if text.strip():
            seen += 1
            if seen == row:
                return first_line + i
    return None


def _data_text(path, raw, data_start, first_line):
    """Decode the frame lines (slow path: diagnostics only), every line end a newline."""
    try:
        text = raw[data_start:].decode('utf-8')
    except UnicodeDecodeError as exc:
        line = first_line + _count_breaks(raw[data_start:data_start + exc.start])
        raise BVHError(path, line, 'not UTF-8 text') from None
    return text.replace('\r\n', '\n').replace('\r', '\n')


def _count_breaks(raw):
    """Return the number of line breaks (CR LF, CR or LF) in ``raw`` bytes."""
    return raw.count(b'\n') + raw.count(b'\r') - raw.count(b'\r\n')


def _parse_frames(path, raw, data_start, first_line, n_frames, n_channels):
    """Parse the frame lines of ``raw`` from byte ``data_start`` into an (F, C) array."""
    if n_channels == 0 or n_frames == 0:
        if raw[data_start:].strip():
            data = _data_text(path, raw, data_start, first_line)
            _diagnose_rows(path, data.split('\n'), first_line, n_frames, n_channels)
        return np.zeros((n_frames, n_channels))
    # numpy's C reader on a stream decoded in chunks: fast, and no copy of the whole text.
    stream = io.BytesIO(raw)
    stream.seek(data_start)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            values = np.loadtxt(io.TextIOWrapper(stream, encoding='utf-8', newline=None),
                                dtype=float, ndmin=2, comments=None)
    except ValueError:
        values = None
    if (values is None or values.shape != (n_frames, n_channels)
            or not np.isfinite(values).all()):
        data = _data_text(path, raw, data_start, first_line)
        _diagnose_rows(path, data.split('\n'), first_line, n_frames, n_channels)
    return values


def _decode(path, raw, first_line):
    """Decode header bytes to text with newline line ends; BVHError on bad UTF-8 or NUL."""
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise BVHError(path, first_line + _count_breaks(raw[:exc.start]),
                       'not UTF-8 text') from None
    if '\x00' in text:
        line = first_line + _count_breaks(raw[:raw.index(b'\x00')])
        raise BVHError(path, line, 'NUL byte in file')
    return text.replace('\r\n', '\n').replace('\r', '\n')


def read_bvh(path, scale=1.0):
    """
    Read a BVH file.

    Parameters
    ----------
    path : str or os.PathLike
        The file to read.
    scale : float
        Multiplies every OFFSET, End Site and position channel (0.01 for centimetres).

    Returns
    -------
    Motion
        ``values`` (F, C): positions in metres (after scale), rotations in degrees.

    Raises
    ------
    BVHError
        For anything malformed, naming the file and line; also when the file cannot be read.

    """
    path = os.fspath(path)
    scale = float(scale)
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f'scale must be positive and finite, got {scale}')
    try:
        with open(path, 'rb') as stream:
            raw = stream.read()
    except OSError as exc:
        raise BVHError(path, None, f'cannot read: {exc.strerror or exc}') from None
    found = _MOTION_RE.search(raw)
    if found is None:
        _decode(path, raw, 1)
        raise BVHError(path, _count_breaks(raw) + 1, 'no MOTION line')
    hierarchy = _decode(path, raw[:found.start()], 1).split('\n')
    skeleton = _parse_hierarchy(path, hierarchy, scale)

    # The two header lines follow MOTION; the frame lines are everything after them.
    pos, line_no, header = found.end(), len(hierarchy), []
    while len(header) < 2:
        brk = _BREAK_RE.search(raw, pos)
        if brk is None:
            raise BVHError(path, line_no, 'MOTION block truncated: missing Frames / Frame Time')
        line_no += 1
        nxt = _BREAK_RE.search(raw, brk.end())
        pos = nxt.start() if nxt is not None else len(raw)
        body = raw[brk.end():pos]
        if body.strip():
            header.append((line_no, _decode(path, body, line_no)))
    brk = _BREAK_RE.search(raw, pos)
    data_start = brk.end() if brk is not None else len(raw)
    (frames_line, frames_text), (time_line, time_text) = header
    rest = _header_value(path, frames_line, frames_text, 'Frames')
    try:
        n_frames = int(rest)
    except ValueError:
        raise BVHError(path, frames_line, f'Frames: {rest!r} is not an integer') from None
    if n_frames < 0:
        raise BVHError(path, frames_line, f'Frames: {n_frames} is negative')
    rest = _header_value(path, time_line, time_text, 'Frame Time')
    try:
        frame_time = float(rest)
    except ValueError:
        raise BVHError(path, time_line, f'Frame Time: {rest!r} is not a number') from None
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise BVHError(path, time_line, f'Frame Time: {rest} must be positive and finite')

    values = _parse_frames(path, raw, data_start, time_line + 1, n_frames,
                           skeleton.n_channels)
    pos_cols = [start + k for j, start in enumerate(skeleton.channel_starts())
                for k, c in enumerate(skeleton.channels[j]) if c.endswith('position')]
    if scale != 1.0 and pos_cols:
        values[:, pos_cols] *= scale
        bad_rows = np.flatnonzero(~np.isfinite(values).all(axis=1))
        if bad_rows.size:
            data = _data_text(path, raw, data_start, time_line + 1)
            line = _row_line(data, time_line + 1, int(bad_rows[0]))
            raise BVHError(path, line, f'position value overflows after scale {scale}')
    return Motion(skeleton, frame_time, values)


def _format_hierarchy(skeleton, precision):
    """Return the HIERARCHY text of ``skeleton`` (offsets written as stored)."""
    out = io.StringIO()
    fmt = f'{{:.{precision}f}}'

    def vec(v):
        return ' '.join(fmt.format(float(x)) for x in v)

    def joint(j, depth):
        pad = '\t' * depth
        kind = 'ROOT' if skeleton.parents[j] < 0 else 'JOINT'
        out.write(f'{pad}{kind} {skeleton.names[j]}\n{pad}{{\n')
        out.write(f'{pad}\tOFFSET {vec(skeleton.offsets[j])}\n')
        chans = skeleton.channels[j]
        out.write(f'{pad}\tCHANNELS {len(chans)}{"".join(" " + c for c in chans)}\n')
        for child in skeleton.children(j):
            joint(child, depth + 1)
        if j in skeleton.end_sites:
            out.write(f'{pad}\tEnd Site\n{pad}\t{{\n')
            out.write(f'{pad}\t\tOFFSET {vec(skeleton.end_sites[j])}\n{pad}\t}}\n')
        out.write(f'{pad}}}\n')

    roots = [j for j in range(skeleton.n_joints) if skeleton.parents[j] < 0]
    if len(roots) != 1:
        raise ValueError(f'a BVH skeleton needs exactly one root, got {len(roots)}')
    out.write('HIERARCHY\n')
    joint(roots[0], 0)
    return out.getvalue()


def write_bvh(motion, path, precision=6):
    """
    Write ``motion`` as a BVH file (positions in the Motion's units, metres as a rule).

    Parameters
    ----------
    motion : Motion
        The take to write.
    path : str or os.PathLike
        Destination file (overwritten).
    precision : int
        Digits after the decimal point for offsets and channel values.

    Raises
    ------
    ValueError
        If a joint name would not survive the round trip or a value is not finite.

    """
    skel = motion.skeleton
    for name in skel.names:
        if not name or any(c.isspace() for c in name) or name in ('{', '}'):
            raise ValueError(f'joint name {name!r} cannot be written to BVH')
    if not np.isfinite(motion.values).all():
        raise ValueError('motion.values holds NaN or inf')
    order = _file_order(skel)
    if order != list(range(skel.n_joints)):
        # BVH lists joints depth-first; a skeleton in another order is written in that order
        # and would read back permuted, so refuse rather than surprise.
        raise ValueError('skeleton joints are not in depth-first order')
    text = _format_hierarchy(skel, precision)
    with open(path, 'w', encoding='utf-8', newline='\n') as stream:
        stream.write(text)
        stream.write(f'MOTION\nFrames: {motion.n_frames}\nFrame Time: {motion.frame_time:.10g}\n')
        if motion.n_frames and skel.n_channels:
            np.savetxt(stream, motion.values, fmt=f'%.{precision}f', delimiter=' ')
        elif motion.n_frames:
            stream.write('\n' * motion.n_frames)


def _file_order(skeleton):
    """Return the depth-first order in which the writer lists the joints."""
    order = []

    def visit(j):
        order.append(j)
        for child in skeleton.children(j):
            visit(child)

    for j in range(skeleton.n_joints):
        if skeleton.parents[j] < 0:
            visit(j)
    return order
