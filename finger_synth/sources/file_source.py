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
The ``file`` source: a recorded skeleton stream in JSON lines, replayed in real time.

File format (``.jsonl``, UTF-8): an optional header line
``{"format": "finger_synth.skeleton_stream", "version": 1}``, then one line per sensor frame,
each exactly one :mod:`finger_synth.sources.body_json` message (so a ``json_stream`` capture,
one message per line, is a valid file). Blank lines are skipped. Frames without ``t`` are
spaced by ``default_period``. A bad line stops loading with :class:`SkeletonFileError`
naming the file and line.
"""

import dataclasses
import json
import math
from pathlib import Path
import time

from finger_synth.sensor.kinect import SensorFrame
from finger_synth.sources.base import PacedPlayback, SkeletonSource, SourceError
from finger_synth.sources.body_json import (BodyFormatError, encode_message, json_value,
                                            parse_message)

FORMAT_NAME = 'finger_synth.skeleton_stream'
FORMAT_VERSION = 1


class SkeletonFileError(SourceError):
    """
    A skeleton stream file that cannot be read; ``str()`` is ``'path:line: cause'``.

    ``line`` is None when no line is to blame (the file cannot be opened, or is empty):
    ``str()`` is then ``'path: cause'``.
    """

    def __init__(self, path, line: int | None, message: str):
        super().__init__(f'{path}: {message}' if line is None else f'{path}:{line}: {message}')
        self.path = str(path)
        self.line = line


def write_skeleton_stream(path, frames_per_time) -> Path:
    """
    Write a skeleton stream file.

    Parameters
    ----------
    path
        file to write (``.jsonl`` by habit).
    frames_per_time
        iterable of lists of SensorFrames, one list per sensor frame (all
        bodies of that frame); the first frame's ``time`` becomes the line's ``t``.

    Returns
    -------
    the path written.

    """
    path = Path(path)
    with path.open('w', encoding='utf-8') as stream:
        stream.write(json.dumps({'format': FORMAT_NAME, 'version': FORMAT_VERSION}) + '\n')
        for frames in frames_per_time:
            stream.write(encode_message(list(frames)) + '\n')
    return path


def read_skeleton_stream(path, default_period: float = 1.0 / 30.0
                         ) -> list[tuple[float, list[SensorFrame]]]:
    """
    Read a skeleton stream file into ``(time_s, [SensorFrame per body])`` groups.

    Frames without ``t`` get ``previous + default_period`` (0 for the first).

    Raises
    ------
    SkeletonFileError
        unreadable file, bad header or line, times not increasing.

    """
    path = Path(path)
    try:
        lines = path.read_bytes().splitlines()
    except OSError as error:
        raise SkeletonFileError(path, None, f'cannot read: {error.strerror or error}') from None
    groups = []
    previous = None
    for number, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        if number == 1 and b'"format"' in raw:
            try:
                header = json_value(raw)
            except BodyFormatError as error:
                raise SkeletonFileError(path, number, f'bad header: {error}') from None
            if not isinstance(header, dict) or header.get('format') != FORMAT_NAME \
                    or header.get('version') != FORMAT_VERSION:
                raise SkeletonFileError(path, number, f'not a {FORMAT_NAME} version '
                                        f'{FORMAT_VERSION} file: {header}')
            continue
        try:
            frames = parse_message(raw)
        except BodyFormatError as error:
            raise SkeletonFileError(path, number, str(error)) from None
        t = frames[0].time if frames else float('nan')
        if not math.isfinite(t):
            t = 0.0 if previous is None else previous + default_period
            frames = [_with_time(f, t) for f in frames]
        if previous is not None and t <= previous:
            raise SkeletonFileError(path, number, f't = {t} does not increase (previous '
                                    f'{previous})')
        previous = t
        groups.append((t, frames))
    if not groups:
        raise SkeletonFileError(path, len(lines) or None, 'no frames')
    return groups


def _with_time(frame: SensorFrame, t: float) -> SensorFrame:
    return dataclasses.replace(frame, time=t)


class FileSource(SkeletonSource):
    """
    Replay a skeleton stream file in real time (see the module docstring for the format).

    Parameters
    ----------
    path
        the ``.jsonl`` file.
    loop
        start again at the end (times keep increasing across loops).
    speed
        playback speed factor.
    default_period
        spacing of frames without ``t`` (s).
    warn
        logger callable (unused: a bad file fails at start).
    clock
        monotonic clock in seconds (injectable for tests).

    Raises
    ------
    SkeletonFileError
        from :meth:`start`, for an unreadable or malformed file.

    """

    def __init__(self, path, loop: bool = True, speed: float = 1.0,
                 default_period: float = 1.0 / 30.0, warn=None, clock=time.monotonic):
        super().__init__(warn)
        self.clock = clock
        self.path = Path(path)
        self.loop = loop
        self.speed = speed
        self.default_period = default_period
        self._playback = None

    def start(self) -> None:
        """Load the whole file (errors name file and line)."""
        groups = read_skeleton_stream(self.path, self.default_period)
        self._playback = PacedPlayback(groups, loop=self.loop, speed=self.speed,
                                       clock=self.clock)
        self.period = self._playback.period

    @property
    def finished(self) -> bool:
        """Tell whether a non-looping replay has delivered its last frame."""
        return self._playback is not None and self._playback.finished

    def poll(self) -> list[SensorFrame]:
        """Return the frames due by now."""
        if self._playback is None:
            raise SourceError('FileSource.poll() before start()')
        return self._playback.poll()
