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
JSON-lines log of joint states: what joint_state_recorder writes and tests read back.

One JSON object per line and message::

    {"stamp_ns": 1797156996164663087, "receive_ns": 1797156996165001234,
     "frame_id": "spine_base_1", "name": ["lh_thumb_cmc_abd", ...],
     "position": [0.12, ...], "velocity": [], "effort": []}

``stamp_ns`` is the message's header stamp, ``receive_ns`` the recorder's clock when it
arrived (both integer nanoseconds); angles in radians. Every line is flushed as it is written,
so a recorder that is killed leaves a readable file (a torn last line is reported, not
guessed at).
"""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np


class RecordingError(ValueError):
    """A log that cannot be read; ``str()`` names the file and line."""


@dataclasses.dataclass
class JointStateRecord:
    """One logged message; positions (N,) radians, velocity/effort empty or (N,)."""

    stamp_ns: int
    receive_ns: int
    frame_id: str
    name: list
    position: np.ndarray
    velocity: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    effort: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))


class JointStateLog:
    """Append JointStateRecords to a new JSON-lines file (``path``'s folder is created)."""

    def __init__(self, path):
        """
        Create (or empty) the log file ``path``.

        Raises OSError whose text names what is in the way: a file where a folder of the
        path should be, a folder where the log should be, or the system's reason.
        """
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError):
            blocking = next(p for p in self.path.parents if p.exists())
            raise OSError(f'{blocking}: exists and is not a folder') from None
        if self.path.is_dir():
            raise OSError(f'{self.path}: is a folder, expected a file name')
        self._file = open(self.path, 'w', encoding='utf-8')
        self.count = 0

    def write(self, record: JointStateRecord):
        """Write one record as one line and flush it."""
        # JSON has no NaN or infinity: they are written as null and read back as NaN.
        def numbers(values):
            return [float(v) if math.isfinite(v) else None for v in np.asarray(values, float)]

        line = json.dumps({'stamp_ns': int(record.stamp_ns),
                           'receive_ns': int(record.receive_ns),
                           'frame_id': str(record.frame_id), 'name': list(record.name),
                           'position': numbers(record.position),
                           'velocity': numbers(record.velocity),
                           'effort': numbers(record.effort)}, allow_nan=False)
        self._file.write(line + '\n')
        self._file.flush()
        self.count += 1

    def close(self):
        """Close the file; safe to call twice."""
        if not self._file.closed:
            self._file.close()

    def __enter__(self):
        """Return self."""
        return self

    def __exit__(self, *exc):
        """Close the file."""
        self.close()


def read_joint_state_log(path) -> list:
    """
    Read a log written by JointStateLog; returns a list of JointStateRecord.

    Raises RecordingError naming the file and line for a line that is not a record (bad JSON,
    missing field, lengths that do not match the names).
    """
    path = Path(path)
    records = []
    try:
        lines = path.read_text(encoding='utf-8').splitlines()
    except OSError as error:
        raise RecordingError(f'{path}: cannot read: {error.strerror or error}') from None
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        where = f'{path}:{number}'
        try:
            data = json.loads(line)
            name = [str(n) for n in data['name']]
            arrays = {key: np.array([np.nan if v is None else float(v)
                                     for v in data.get(key, [])])
                      for key in ('position', 'velocity', 'effort')}
            record = JointStateRecord(int(data['stamp_ns']), int(data['receive_ns']),
                                      str(data.get('frame_id', '')), name, **arrays)
        except (ValueError, TypeError, KeyError) as error:
            raise RecordingError(f'{where}: not a joint state record: {error}') from None
        if len(record.position) != len(name):
            raise RecordingError(f'{where}: {len(record.position)} positions for '
                                 f'{len(name)} names')
        for key in ('velocity', 'effort'):
            if len(getattr(record, key)) not in (0, len(name)):
                raise RecordingError(f'{where}: {key} has {len(getattr(record, key))} values '
                                     f'for {len(name)} names')
        records.append(record)
    return records
