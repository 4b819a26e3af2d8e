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
Training takes: BVH files and ``labels.csv`` in, :class:`Take` objects at the sensor rate out.

Per take: :func:`finger_synth.motion.take.read_take` (the BVH read once, its skeleton mapped,
in metres), resampled to the sensor rate, projected onto the Kinect layout with
:func:`finger_synth.sensor.projection.project_to_sensor` (the same code the simulated sensor
uses), the 20 finger angles per hand (:func:`finger_synth.motion.finger_angles.finger_angles`)
and the labels per frame. Training and evaluation both load takes here.

Labels. ``labels.csv`` in a data directory has the header ``file,class,start_frame,end_frame``
with frames at the BVH's own rate, both ends inclusive (a later row wins a shared frame);
``file`` is the BVH's file name (with or without ``.bvh``); an empty class marks unlabelled
frames. A frame at the sensor rate takes the label whose range holds the source frame nearest
its time. Every row must name a take of its directory and lie within that take; a bad row is
refused with ``<file>:<line>: <field>: <reason>``.
"""

import csv
import dataclasses
import hashlib
import os
from pathlib import Path
import sys

from finger_synth.motion.finger_angles import finger_angles
from finger_synth.motion.mapping import MappingError
from finger_synth.motion.sides import SIDES
from finger_synth.motion.take import read_take
from finger_synth.sensor.projection import project_to_sensor
import numpy as np

LABEL_COLUMNS = ('file', 'class', 'start_frame', 'end_frame')


class TrainingDataError(ValueError):
    """Bad training input; ``str()`` names the file (and line, field) at fault."""


@dataclasses.dataclass
class Take:
    """
    One mocap take at the sensor rate, ready for training or evaluation.

    Attributes
    ----------
    name : str
        File stem.
    path : str
        The BVH file.
    skeleton : SensorSkeleton
        Noise-free sensor-layout skeleton, T frames at ``fps``.
    fingers : dict[str, np.ndarray]
        Side -> (T, 20) finger angles, radians.
    labels : list[str]
        T gesture labels ('' where unlabelled).
    mapping : SkeletonMapping
        The mapping used for this take.
    source_fps : float
        The BVH's own rate.
    motion : Motion or None
        The take resampled to the sensor rate, in metres (what ``skeleton`` and ``fingers``
        were computed from).

    """

    name: str
    path: str
    skeleton: object
    fingers: dict
    labels: list
    mapping: object
    source_fps: float
    motion: object = dataclasses.field(default=None, repr=False)

    def __len__(self):
        """Return the number of frames."""
        return len(self.labels)


def report_progress(enabled, message):
    """Print ``message`` on stderr when ``enabled`` (the pipeline's progress lines)."""
    if enabled:
        print(message, file=sys.stderr, flush=True)


def _bvh_files(data_dirs):
    """Return [(bvh path, labels.csv path or None)] for every take, sorted per directory."""
    if isinstance(data_dirs, (str, os.PathLike)):
        data_dirs = [data_dirs]
    found = []
    for entry in data_dirs:
        entry = Path(entry)
        if entry.is_dir():
            files = sorted(p for p in entry.iterdir()
                           if p.suffix.lower() == '.bvh' and p.is_file())
            if not files:
                raise TrainingDataError(f'{entry}: no .bvh files in this directory')
            labels = entry / 'labels.csv'
            found.extend((p, labels if labels.is_file() else None) for p in files)
        elif entry.is_file() and entry.suffix.lower() == '.bvh':
            labels = entry.parent / 'labels.csv'
            found.append((entry, labels if labels.is_file() else None))
        elif not entry.exists():
            raise TrainingDataError(f'{entry}: no such file or directory')
        else:
            raise TrainingDataError(f'{entry}: not a directory of BVH takes or a .bvh file')
    if not found:
        raise TrainingDataError('no training data given')
    names = [p.stem for p, _ in found]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise TrainingDataError(f'take names appear twice: {duplicates}')
    return found


@dataclasses.dataclass(frozen=True)
class LabelRow:
    """
    One row of a labels.csv file.

    Attributes
    ----------
    take : str
        The take's name (file stem).
    label : str
        Gesture class ('' for unlabelled frames).
    start, end : int
        First and last frame at the BVH's rate, inclusive.
    where : str
        ``<file>:<line>`` of the row, for messages.

    """

    take: str
    label: str
    start: int
    end: int
    where: str


def read_label_rows(path):
    """
    Read every row of a labels.csv file, with its line.

    Parameters
    ----------
    path : str or Path
        The file (header ``file,class,start_frame,end_frame``).

    Returns
    -------
    list[LabelRow]
        In file order, unlabelled rows included; frames at the BVH's rate, ends inclusive
        (the convention :mod:`finger_synth.corpus.generator` writes: a take's rows tile it,
        each starting at the previous ``end_frame + 1``).

    Raises
    ------
    TrainingDataError
        ``<file>:<line>: <field>: <reason>`` for a malformed row.

    """
    path = Path(path)
    rows = []
    try:
        with open(path, newline='', encoding='utf-8') as stream:
            reader = csv.reader(stream)
            header = next(reader, None)
            if header is None or tuple(h.strip() for h in header) != LABEL_COLUMNS:
                raise TrainingDataError(f'{path}:1: expected the header '
                                        f'{",".join(LABEL_COLUMNS)}, got {header!r}')
            for row in reader:
                where = f'{path}:{reader.line_num}'
                if not row or all(not cell.strip() for cell in row):
                    continue
                if len(row) != len(LABEL_COLUMNS):
                    raise TrainingDataError(f'{where}: expected 4 fields, got {len(row)}')
                name, label = row[0].strip(), row[1].strip()
                if not name:
                    raise TrainingDataError(f'{where}: file: empty')
                frames = []
                for field, text in zip(LABEL_COLUMNS[2:], row[2:]):
                    try:
                        frames.append(int(text.strip()))
                    except ValueError:
                        raise TrainingDataError(f'{where}: {field}: not an integer: '
                                                f'{text!r}') from None
                start, end = frames
                if start < 0 or end < start:
                    # A negative start is the start's fault; it was blamed on end_frame.
                    raise TrainingDataError(f"{where}: {'start' if start < 0 else 'end'}_frame: "
                                            f'need 0 <= start_frame <= end_frame, got {start}, '
                                            f'{end}')
                stem = name[:-4] if name.lower().endswith('.bvh') else name
                rows.append(LabelRow(stem, label, start, end, where))
    except OSError as error:
        raise TrainingDataError(f'{path}: cannot read: {error.strerror or error}') from None
    except UnicodeDecodeError:
        raise TrainingDataError(f'{path}: not UTF-8 text') from None
    except csv.Error as error:
        raise TrainingDataError(f'{path}: not valid CSV: {error}') from None
    return rows


def check_label_rows(rows, n_frames):
    """
    Refuse label rows that reach past the end of their take.

    Parameters
    ----------
    rows : list[LabelRow]
        One take's rows.
    n_frames : int
        Frames of the take at the BVH's rate.

    Raises
    ------
    TrainingDataError
        ``<file>:<line>: start_frame|end_frame: <reason>`` for the first bad row.

    """
    for row in rows:
        for field, frame in (('start_frame', row.start), ('end_frame', row.end)):
            if frame >= n_frames:
                raise TrainingDataError(f'{row.where}: {field}: {frame} is past the end of '
                                        f'take {row.take!r} (frames 0 to {n_frames - 1})')


def frame_labels(ranges, times, source_fps, n_source_frames):
    """
    Labels per sensor-rate frame.

    Parameters
    ----------
    ranges : list[tuple[str, int, int]]
        (class, start_frame, end_frame) at the source rate, inclusive.
    times : np.ndarray, shape (T,)
        Sensor-rate frame times, seconds from the take's start.
    source_fps : float
        Source rate, Hz.
    n_source_frames : int
        Frames in the source, for the range check.

    Returns
    -------
    list[str]
        T labels ('' where none).

    """
    source = np.clip(np.rint(np.asarray(times) * source_fps).astype(int), 0,
                     max(n_source_frames - 1, 0))
    labels = [''] * len(source)
    for label, start, end in ranges:
        for k in np.flatnonzero((source >= start) & (source <= end)):
            labels[k] = label
    return labels


def load_take(path, skeleton=None, fps=30.0, scale=None, label_rows=None):
    """
    Load one take at the sensor rate.

    Parameters
    ----------
    path : str or Path
        BVH file.
    skeleton : None, str, dict or SkeletonMapping
        Joint mapping: None detects a preset, else a preset name or YAML path.
    fps : float
        Sensor rate, Hz.
    scale : float, optional
        BVH units to metres; None detects centimetre files.
    label_rows : list[LabelRow], optional
        This take's rows of labels.csv (checked against its length).

    Returns
    -------
    Take

    """
    path = Path(path)
    try:
        mocap = read_take(path, skeleton, scale)
    except MappingError as error:
        raise TrainingDataError(f'{path}: {error}') from None
    motion = mocap.motion
    if motion.n_frames < 2:
        raise TrainingDataError(f'{path}: needs at least 2 frames, has {motion.n_frames}')
    sensor_rate = mocap.at_rate(fps)
    sensor = project_to_sensor(sensor_rate, mocap.mapping)
    fingers = {side: finger_angles(sensor_rate, mocap.mapping, side) for side in SIDES}
    times = np.asarray(sensor.times, float)
    rows = label_rows or []
    check_label_rows(rows, motion.n_frames)
    ranges = [(row.label, row.start, row.end) for row in rows if row.label]
    labels = frame_labels(ranges, times - times[0], motion.fps, motion.n_frames)
    return Take(path.stem, str(path), sensor, fingers, labels, mocap.mapping, motion.fps,
                sensor_rate)


def load_takes(data_dirs, skeleton=None, fps=30.0, scale=None, progress=False):
    """
    Load every take of the data directories (sorted by file name within a directory).

    Parameters
    ----------
    data_dirs : str, Path or list of them
        Directories of BVH takes with an optional labels.csv, or single .bvh files.
    skeleton : None, str, dict or SkeletonMapping
        Joint mapping (None: detect the preset).
    fps : float
        Sensor rate, Hz.
    scale : float, optional
        BVH units to metres (None: detect).
    progress : bool
        Report each take on stderr.

    Returns
    -------
    list[Take]

    Raises
    ------
    TrainingDataError
        Missing or malformed files, labels naming unknown takes, unmappable skeletons.

    """
    files = _bvh_files(data_dirs)
    label_tables = {}
    for _, labels_path in files:
        if labels_path is not None and labels_path not in label_tables:
            label_tables[labels_path] = read_label_rows(labels_path)
    for labels_path, rows in label_tables.items():
        # Against every take beside the file, so that training on some of them works.
        stems = {p.stem for p in labels_path.parent.iterdir() if p.suffix.lower() == '.bvh'}
        for row in rows:
            if row.take not in stems:
                raise TrainingDataError(f'{row.where}: file: take {row.take!r} is not in the '
                                        f'directory {str(labels_path.parent)!r}')
    takes = []
    for k, (path, labels_path) in enumerate(files):
        report_progress(progress, f'loading take {k + 1}/{len(files)}: {path.name}')
        rows = [row for row in label_tables.get(labels_path, []) if row.take == path.stem]
        takes.append(load_take(path, skeleton, fps, scale, rows))
    return takes


def data_fingerprint(data_dirs):
    """Return the SHA-256 over the names and bytes of every BVH and labels.csv used."""
    digest = hashlib.sha256()
    seen = set()
    for path, labels_path in _bvh_files(data_dirs):
        for item in (path, labels_path):
            if item is None or item in seen:
                continue
            seen.add(item)
            digest.update(item.name.encode('utf-8') + b'\0')
            digest.update(item.read_bytes())
    return digest.hexdigest()
