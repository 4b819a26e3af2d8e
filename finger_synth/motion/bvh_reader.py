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
The BVH reader: a vectorised parse of the frame lines, errors naming file and line.

The containers and conventions it fills are in :mod:`finger_synth.motion.bvh`.
"""

import io
import math
import os
import re
import warnings

from finger_synth.motion.bvh import BVHError, Motion, normalise_channel, Skeleton
import numpy as np

# A MOTION line: the keyword alone on its line (any line-end convention).
_MOTION_RE = re.compile(rb'(?:^|(?<=[\r\n]))[ \t]*MOTION[ \t]*(?=\r|\n|$)')
_BREAK_RE = re.compile(rb'\r\n|\r|\n')
# Deeper nesting than any body needs would only exhaust the parser's recursion.
_MAX_DEPTH = 256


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


def _channels(toks, path, name):
    """Read joint ``name``'s ``CHANNELS n name...``; return the normalised channel names."""
    toks.expect('CHANNELS')
    count_line = toks.line()
    count = toks.integer(f'joint {name!r} CHANNELS count')
    if not 0 <= count <= 6:
        raise BVHError(path, count_line, f'joint {name!r}: {count} channels, expected 0 to 6')
    chans = []
    for _ in range(count):
        line = toks.line()
        tok = toks.take(f'joint {name!r} channel name')
        chan = normalise_channel(tok)
        if chan is None and line != count_line:
            # A word past the CHANNELS line: the count, not that word, is wrong.
            raise BVHError(path, count_line, f'joint {name!r}: CHANNELS {count} but '
                           f'{len(chans)} channel names')
        if chan is None:
            raise BVHError(path, line, f'joint {name!r}: {tok!r} is not a channel name')
        if chan in chans:
            raise BVHError(path, line, f'joint {name!r}: channel {chan} repeated')
        chans.append(chan)
    return tuple(chans)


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

    def joint(parent, depth, keyword, keyword_line):
        line = toks.line()
        if depth > _MAX_DEPTH:
            raise BVHError(path, line, f'joints nested deeper than {_MAX_DEPTH}')
        name = toks.take('joint name')
        if name in ('{', '}'):
            # The name belongs on the keyword's line; the brace's line would mislead.
            raise BVHError(path, keyword_line,
                           f'expected a joint name after {keyword}, got {name!r}')
        if name in names:
            raise BVHError(path, line, f'joint name {name!r} is used twice')
        toks.expect('{')
        j = len(names)
        names.append(name)
        parents.append(parent)
        offsets.append(offset(f'joint {name!r}'))
        channels.append(_channels(toks, path, name))
        while True:
            line = toks.line()
            tok = toks.take(f"'}}' closing joint {name!r}")
            if tok == '}':
                return
            if tok == 'JOINT':
                joint(j, depth + 1, tok, line)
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

    root_line = toks.line()
    toks.expect('ROOT')
    joint(-1, 0, 'ROOT', root_line)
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


def _motion_header(path, raw, pos, line_no):
    """
    Parse the Frames and Frame Time lines that follow the MOTION keyword.

    Parameters
    ----------
    path : str
        The file, for messages.
    raw : bytes
        The whole file.
    pos : int
        Byte offset just after the MOTION keyword.
    line_no : int
        1-based line number of the MOTION line.

    Returns
    -------
    tuple
        ``(n_frames, frame_time, data_start, time_line)``: the frame count, seconds per
        frame, the byte offset of the first frame line and the Frame Time line's number.

    """
    # The two header lines follow MOTION; the frame lines are everything after them.
    header = []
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
    return n_frames, frame_time, data_start, time_line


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

    n_frames, frame_time, data_start, time_line = _motion_header(path, raw, found.end(),
                                                                 len(hierarchy))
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
