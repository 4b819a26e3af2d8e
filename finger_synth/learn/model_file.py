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
The model file: one ``numpy.savez`` archive, no pickle, with its JSON metadata inside.

Layout (format version 1): members ``<side>.<field>.npy`` hold each hand's
``HierarchicalHMM.to_arrays()`` (float64, int64 or unicode arrays only), and ``metadata.npy``
holds a UTF-8 JSON document as a uint8 array::

    {"format": "finger_synth.model", "format_version": 1, "hands": ["left", "right"],
     "feature_spec": {...}, "skeleton_mapping": {...}, "joint_names": {...},
     "training_params": {...}, "fingerprint": "...", "metadata": {...}}

The fields, dtypes and shapes are declared once in :mod:`~finger_synth.learn.model_schema`.

The loader refuses what is not a regular file (a device such as ``/dev/zero``, a FIFO, a
directory) without reading it, and bounds memory before reading any data: the file, the sum
of the members' sizes from the zip directory and each array's size from its ``.npy`` header
must stay within ``max_bytes`` (``MAX_MODEL_BYTES`` by default), so a zip bomb is refused from
its directory. It accepts only the members of the schema, reads each ``.npy`` header itself,
refuses object (pickled) dtypes before touching any data, and validates everything the
synthesis node uses (the arrays, the feature specification, the joint names of every hand).
Every failure maps to :class:`ModelFileError` naming the file and the field.
"""

import io
import json
import math
import os
from pathlib import Path
import stat
import zipfile

from finger_synth.learn.features import HandFeatureSpec
from finger_synth.learn.hhmm import HierarchicalHMM
from finger_synth.learn.model import FingerModel
from finger_synth.learn.model_schema import HAND_FIELDS
from finger_synth.motion.sides import SIDES
import numpy as np

FORMAT = 'finger_synth.model'
FORMAT_VERSION = 1
METADATA_MEMBER = 'metadata'
# Uncompressed bytes a model file may hold: about 20,000 frame-states with their joint
# covariances (the default corpus's model is about 40 MB).
MAX_MODEL_BYTES = 512 * 1024 ** 2
_ALLOWED_KINDS = 'fiuUb'
# A header larger than this is not one numpy wrote for us.
_MAX_HEADER = 10000


class ModelFileError(ValueError):
    """A model file that cannot be loaded; ``str()`` names the file and field."""

    def __init__(self, path, field, message):
        """
        Record where the problem is.

        Parameters
        ----------
        path
            the model file.
        field
            the member or metadata key at fault ('' for the whole file).
        message
            what is wrong.

        """
        self.path = str(path)
        self.field = field
        where = f'{self.path}: {field}: ' if field else f'{self.path}: '
        super().__init__(where + message)


def save_model(model, path):
    """
    Write a FingerModel to ``path`` (numpy.savez, no object arrays).

    Parameters
    ----------
    model
        FingerModel with at least one hand.
    path
        destination file (conventionally ``*.npz``).

    Raises
    ------
    ValueError: no hands, an unknown side, or metadata that is not JSON-able.

    """
    if isinstance(path, FingerModel) and not isinstance(model, FingerModel):
        # docs/interfaces.md once wrote save_model(path, model): accept that order too.
        model, path = path, model
    if not isinstance(model, FingerModel):
        raise ValueError(f'model: expected a FingerModel, got {type(model).__name__}')
    if not model.hands:
        raise ValueError('model.hands: a model needs at least one hand')
    for side in model.hands:
        if side not in SIDES:
            raise ValueError(f'model.hands: unknown side {side!r}, expected one of {SIDES}')
    try:
        check_model_fields(model)
    except _FieldError as error:
        raise ValueError(f'model.{error.field}: {error.reason}') from None
    arrays = {}
    for side, hhmm in model.hands.items():
        for name, value in hhmm.to_arrays().items():
            value = np.asarray(value)
            if value.dtype.kind not in _ALLOWED_KINDS:
                raise ValueError(f'{side}.{name}: dtype {value.dtype} cannot be stored')
            arrays[f'{side}.{name}'] = value
    document = {
        'format': FORMAT, 'format_version': FORMAT_VERSION, 'hands': sorted(model.hands),
        'feature_spec': model.feature_spec, 'skeleton_mapping': model.skeleton_mapping,
        'joint_names': model.joint_names, 'training_params': model.training_params,
        'fingerprint': model.fingerprint, 'metadata': model.metadata,
    }
    try:
        text = json.dumps(document, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as error:
        raise ValueError(f'model metadata is not JSON-able: {error}') from None
    arrays[METADATA_MEMBER] = np.frombuffer(text.encode('utf-8'), dtype=np.uint8)
    with open(path, 'wb') as stream:
        np.savez(stream, **arrays)


class _FieldError(ValueError):
    """A model field that the runtime could not use (named, without the file)."""

    def __init__(self, field, reason):
        self.field, self.reason = field, reason
        super().__init__(f'{field}: {reason}')


def check_model_fields(model):
    """
    Check what the synthesis node takes from a model besides the HHMMs.

    Parameters
    ----------
    model
        FingerModel with fitted hands.

    Raises
    ------
    ValueError: ``feature_spec`` not a valid HandFeatureSpec (unknown or bad fields) or not
        giving every hand's number of hand features; ``joint_names`` without a list of F
        distinct strings for every hand. The message names the field.

    """
    try:
        spec = HandFeatureSpec.from_dict(model.feature_spec)
    except (TypeError, ValueError) as error:
        raise _FieldError('feature_spec', str(error)) from None
    if not isinstance(model.joint_names, dict):
        raise _FieldError('joint_names', 'expected a JSON object side -> list of names')
    for side, hhmm in sorted(model.hands.items()):
        if spec.n_features != int(hhmm.n_hand_features):
            raise _FieldError('feature_spec', f'gives {spec.n_features} hand features, the '
                              f'{side} hand has {int(hhmm.n_hand_features)}')
        names = model.joint_names.get(side)
        count = hhmm.n_finger_features_
        if not isinstance(names, list) or len(names) != count or \
                not all(isinstance(n, str) and n for n in names) or len(set(names)) != count:
            raise _FieldError(f'joint_names.{side}', f'expected a list of {count} distinct '
                              f'non-empty strings (one per finger output), got {names!r:.200}')
    unknown = sorted(set(model.joint_names) - set(model.hands))
    if unknown:
        raise _FieldError('joint_names', f'names for hands the model does not have: {unknown}')


def _open_regular(path, max_bytes):
    """Open ``path`` for reading only if it is a regular file within ``max_bytes``."""
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer before we can refuse it.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, 'O_CLOEXEC', 0))
    except FileNotFoundError:
        raise ModelFileError(path, '', 'no such file') from None
    except IsADirectoryError:
        raise ModelFileError(path, '', 'not a regular file (a directory)') from None
    except OSError as error:
        raise ModelFileError(path, '', f'cannot open: {error.strerror}') from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        kind = 'a directory' if stat.S_ISDIR(info.st_mode) else \
            'a FIFO' if stat.S_ISFIFO(info.st_mode) else 'a device or other special file'
        raise ModelFileError(path, '', f'not a regular file ({kind})')
    if info.st_size > max_bytes:
        os.close(fd)
        raise ModelFileError(path, '', f'file of {info.st_size} bytes exceeds the bound of '
                             f'{max_bytes} bytes')
    return os.fdopen(fd, 'rb')


def _check_directory(archive, path, max_bytes):
    """Refuse unknown members and sizes over the bound from the zip directory alone."""
    if METADATA_MEMBER + '.npy' not in archive.namelist():
        raise ModelFileError(path, METADATA_MEMBER, 'missing (not a finger_synth model file)')
    total = 0
    for info in archive.infolist():
        name = info.filename
        field = name[:-4]
        side, _, hand_field = field.partition('.')
        if not name.endswith('.npy') or not (
                field == METADATA_MEMBER or (side in SIDES and hand_field in HAND_FIELDS)):
            raise ModelFileError(path, name, 'unexpected member (not a field of the model '
                                 'file schema)')
        total += info.file_size
        if total > max_bytes:
            raise ModelFileError(path, field, f'declares {info.file_size} bytes, the members '
                                 f'so far {total}: over the bound of {max_bytes} bytes')


def _read_header(stream, version):
    """Return (shape, fortran, dtype) of a .npy header of at most _MAX_HEADER bytes."""
    # The length is checked here rather than with max_header_size, which numpy < 1.24
    # (Humble's, Jazzy's) lacks.
    width = 2 if version == (1, 0) else 4
    length_bytes = stream.read(width)
    length = int.from_bytes(length_bytes, 'little')
    if len(length_bytes) != width or length > _MAX_HEADER:
        raise ValueError(f'header of {length} bytes (at most {_MAX_HEADER})')
    header = io.BytesIO(length_bytes + stream.read(length))
    if version == (1, 0):
        return np.lib.format.read_array_header_1_0(header)
    return np.lib.format.read_array_header_2_0(header)


def _read_member(archive, name, path):
    """Read one .npy member without ever unpickling."""
    field = name[:-4]
    try:
        with archive.open(name) as stream:
            version = np.lib.format.read_magic(stream)
            if version not in ((1, 0), (2, 0), (3, 0)):
                raise ModelFileError(path, field, f'unsupported .npy version {version}')
            shape, fortran, dtype = _read_header(stream, version)
            if dtype.hasobject or dtype.kind not in _ALLOWED_KINDS or dtype.fields:
                raise ModelFileError(path, field, f'refused dtype {dtype} (no objects, no '
                                     'records: the loader never unpickles)')
            count = math.prod(int(n) for n in shape)
            size = count * dtype.itemsize
            declared = archive.getinfo(name).file_size
            if count < 0 or size > declared:
                raise ModelFileError(path, field, f'header declares {size} bytes of data, '
                                     f'the member holds at most {declared}')
            data = stream.read(size)
    except ModelFileError:
        raise
    except Exception as error:  # noqa: B902 - zip/zlib/format errors all mean a bad file
        raise ModelFileError(path, field, f'unreadable ({type(error).__name__}: {error})') \
            from None
    if len(data) != size:
        raise ModelFileError(path, field, f'truncated: {len(data)} of {size} bytes')
    order = 'F' if fortran else 'C'
    try:
        return np.frombuffer(data, dtype=dtype).reshape(shape, order=order).copy()
    except ValueError as error:
        raise ModelFileError(path, field, f'inconsistent header: {error}') from None


def _read_archive(path, max_bytes):
    with _open_regular(path, max_bytes) as stream:
        try:
            archive = zipfile.ZipFile(stream)
        except Exception as error:  # noqa: B902 - any failure to open is a bad file
            raise ModelFileError(path, '', f'not a model file (not a readable zip archive: '
                                 f'{type(error).__name__}: {error})') from None
        with archive:
            _check_directory(archive, path, max_bytes)
            return {name[:-4]: _read_member(archive, name, path)
                    for name in archive.namelist()}


def _read_metadata(arrays, path):
    if METADATA_MEMBER not in arrays:
        raise ModelFileError(path, METADATA_MEMBER, 'missing (not a finger_synth model file)')
    raw = arrays.pop(METADATA_MEMBER)
    if raw.dtype != np.uint8 or raw.ndim != 1:
        raise ModelFileError(path, METADATA_MEMBER, f'expected a 1-D uint8 array, got '
                             f'{raw.dtype} {raw.shape}')
    try:
        document = json.loads(raw.tobytes().decode('utf-8'))
    except (UnicodeDecodeError, ValueError, RecursionError) as error:
        raise ModelFileError(path, METADATA_MEMBER, f'invalid JSON: {error}') from None
    if not isinstance(document, dict) or document.get('format') != FORMAT:
        raise ModelFileError(path, 'metadata.format', f'expected {FORMAT!r}')
    version = document.get('format_version')
    # type(): JSON true equals 1 in Python, and 1.0 is no version this writer ever wrote.
    if type(version) is not int or version != FORMAT_VERSION:
        raise ModelFileError(path, 'metadata.format_version',
                             f'file has version {version!r}, this finger_synth reads '
                             f'version {FORMAT_VERSION}')
    hands = document.get('hands')
    if not isinstance(hands, list) or not hands or any(h not in SIDES for h in hands) or \
            len(set(hands)) != len(hands):
        raise ModelFileError(path, 'metadata.hands', f'expected a non-empty list of distinct '
                             f'sides of {SIDES}, got {hands!r:.200}')
    expected = {'feature_spec': dict, 'skeleton_mapping': dict, 'joint_names': dict,
                'training_params': dict, 'fingerprint': str, 'metadata': dict}
    for key, kind in expected.items():
        if not isinstance(document.get(key), kind):
            raise ModelFileError(path, f'metadata.{key}', f'expected a JSON {kind.__name__}')
    return document


def load_model(path, max_bytes=MAX_MODEL_BYTES):
    """
    Read a model file written by :func:`save_model`.

    Parameters
    ----------
    path
        the model file.
    max_bytes
        bound on the file's size and on the uncompressed size of its arrays together.

    Returns
    -------
    FingerModel.

    Raises
    ------
    ModelFileError: not a regular file, over ``max_bytes``, another format version, a
        truncated or corrupt file, missing or unknown arrays, wrong shapes or dtypes, a
        feature specification or joint names the runtime cannot use (naming the file and the
        field).

    """
    path = Path(path)
    arrays = _read_archive(path, max_bytes)
    document = _read_metadata(arrays, path)
    hands = {}
    for side in document['hands']:
        prefix = side + '.'
        own = {name[len(prefix):]: value for name, value in arrays.items()
               if name.startswith(prefix)}
        try:
            hands[side] = HierarchicalHMM.from_arrays(own)
        except ValueError as error:
            raise ModelFileError(path, prefix + str(error).split(':', 1)[0],
                                 str(error).split(':', 1)[-1].strip()) from None
        except Exception as error:  # noqa: B902 - numerical failure on corrupt content
            raise ModelFileError(path, side, f'invalid content ({type(error).__name__}: '
                                 f'{error})') from None
    model = FingerModel(
        hands=hands, feature_spec=document['feature_spec'],
        skeleton_mapping=document['skeleton_mapping'], joint_names=document['joint_names'],
        training_params=document['training_params'], fingerprint=document['fingerprint'],
        metadata=document['metadata'])
    try:
        check_model_fields(model)
    except _FieldError as error:
        raise ModelFileError(path, f'metadata.{error.field}', error.reason) from None
    return model
