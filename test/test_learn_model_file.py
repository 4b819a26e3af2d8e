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

"""Model file: round trip, refusals with named fields, no unpickling, size bounds, fuzz."""

import io
import json
import os
from pathlib import Path
import struct
import tracemalloc
import zipfile
import zlib

from finger_synth.evaluation.synthetic import make_synthetic_hhmm
from finger_synth.learn.features import HandFeatureSpec
from finger_synth.learn.model import FingerModel
from finger_synth.learn.model_file import (FORMAT_VERSION, load_model, MAX_MODEL_BYTES,
                                           ModelFileError, save_model)
from finger_synth.learn.model_schema import schema_markdown
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest

N_HAND, N_FINGER = 3, 2
UNPICKLED = []


def _spring():
    UNPICKLED.append(True)
    return 0


class _Trap:
    """An object whose unpickling would leave a trace."""

    def __reduce__(self):
        return (_spring, ())


def _model():
    return FingerModel(
        hands={'left': make_synthetic_hhmm(4, 3, N_HAND, N_FINGER, seed=1,
                                           covariance_type='full', store_covariances=True),
               'right': make_synthetic_hhmm(6, 2, N_HAND, N_FINGER, seed=2,
                                            covariance_type='tied', exit_probability=0.25)},
        feature_spec=HandFeatureSpec(groups=('forearm',), weights={'forearm': 0.5}).to_dict(),
        skeleton_mapping={'preset': 'vicon', 'roles': {'wrist_r': 'RightHand'}},
        joint_names={'left': ['lh_a', 'lh_b'], 'right': ['rh_a', 'rh_b']},
        training_params={'static_threshold': 0.05, 'min_length': 3},
        fingerprint='sha256:0123abcd',
        metadata={'table1': [[1, 2], [3, 4]], 'note': 'ünïcode'})


@pytest.fixture(scope='module')
def saved(tmp_path_factory):
    path = tmp_path_factory.mktemp('model') / 'model.npz'
    save_model(_model(), path)
    return path


def _members(path):
    with np.load(path, allow_pickle=False) as archive:  # our own file: plain arrays
        return {name: archive[name] for name in archive.files}


def _rewrite(members, path, **changes):
    members = dict(members)
    for name, value in changes.items():
        if value is None:
            del members[name]
        else:
            members[name] = value
    with open(path, 'wb') as stream:
        np.savez(stream, **members)
    return path


def _with_metadata(members, **updates):
    document = json.loads(members['metadata'].tobytes().decode())
    document.update(updates)
    return np.frombuffer(json.dumps(document).encode(), dtype=np.uint8)


def test_round_trip_keeps_every_array_and_field(saved):
    original = _model()
    loaded = load_model(saved)
    assert sorted(loaded.hands) == ['left', 'right']
    for side in ('left', 'right'):
        before, after = original.hands[side].to_arrays(), loaded.hands[side].to_arrays()
        assert sorted(before) == sorted(after)
        for name in before:
            np.testing.assert_array_equal(after[name], before[name], err_msg=f'{side}.{name}')
            assert after[name].dtype == before[name].dtype
    for field in ('feature_spec', 'skeleton_mapping', 'joint_names', 'training_params',
                  'fingerprint', 'metadata'):
        assert getattr(loaded, field) == getattr(original, field)
    hand = np.random.default_rng(0).normal(size=(30, N_HAND))
    for side in ('left', 'right'):
        ours = original.estimator(side).filter_batch(hand)
        theirs = loaded.estimator(side).filter_batch(hand)
        np.testing.assert_array_equal(ours.fingers, theirs.fingers)


def test_save_accepts_the_interfaces_md_argument_order(tmp_path):
    path = tmp_path / 'swapped.npz'
    save_model(path, _model())
    assert load_model(path).fingerprint == 'sha256:0123abcd'


def test_save_refuses_what_cannot_be_stored(tmp_path):
    model = _model()
    model.metadata = {'bad': object()}
    with pytest.raises(ValueError, match='JSON'):
        save_model(model, tmp_path / 'x.npz')
    with pytest.raises(ValueError, match='at least one hand'):
        save_model(FingerModel(), tmp_path / 'y.npz')
    with pytest.raises(ValueError, match='unknown side'):
        save_model(FingerModel(hands={'middle': _model().hands['left']}), tmp_path / 'z.npz')


@pytest.mark.parametrize('version, shown', [
    (FORMAT_VERSION + 1, 'version 2'), (True, 'version True'), (1.0, 'version 1.0')])
def test_another_format_version_is_refused(saved, tmp_path, version, shown):
    members = _members(saved)
    path = _rewrite(members, tmp_path / 'v2.npz',
                    metadata=_with_metadata(members, format_version=version))
    with pytest.raises(ModelFileError, match=f'format_version.*{shown}') as caught:
        load_model(path)
    assert caught.value.path == str(path) and caught.value.field == 'metadata.format_version'


@pytest.mark.parametrize('fraction', [0.0, 0.1, 0.5, 0.9, 0.999])
def test_a_truncated_file_is_refused(saved, tmp_path, fraction):
    data = saved.read_bytes()
    path = tmp_path / 'cut.npz'
    path.write_bytes(data[:int(len(data) * fraction)])
    with pytest.raises(ModelFileError, match='cut.npz'):
        load_model(path)


@pytest.mark.parametrize('field, value, message', [
    ('right.means', np.zeros((5, 5)), 'right.means: expected shape'),
    ('left.covariances', np.zeros((12, 5, 4)), 'left.covariances: expected shape'),
    ('right.gains', np.zeros((6, 2, 3), dtype=np.int64), 'right.gains: expected dtype'),
    ('left.submodel_length', np.array([3, 3, 0, 3]), 'left.submodel_length'),
    ('right.hand_covariances', -np.ones((6, 3, 3)), 'right.hand_covariances'),
    ('right.gains', None, 'right.gains: missing'),
    ('metadata', None, 'metadata: missing'),
    ('metadata', np.frombuffer(b'{not json', dtype=np.uint8), 'metadata: invalid JSON'),
    ('metadata', np.zeros(3), 'metadata: expected a 1-D uint8'),
    ('left.means', np.array(['a', 'b']), 'left.means: expected dtype'),
])
def test_wrong_or_missing_arrays_are_refused_naming_the_field(saved, tmp_path, field, value,
                                                              message):
    path = _rewrite(_members(saved), tmp_path / 'bad.npz', **{field: value})
    with pytest.raises(ModelFileError, match=message):
        load_model(path)


@pytest.mark.parametrize('field, cut, message', [
    # F comes from means (F = D - H): the arrays after it that agree on F outvote it.
    ('left.means', (slice(None), slice(1, None)),
     r'left.means: its shape \(12, 4\) gives F=1, but gains, offsets have F=2'),
    # An array cut alone is named itself.
    ('left.offsets', (slice(None), slice(1, None)),
     r'left.offsets: expected shape \(12, 2\), got \(12, 1\)'),
    ('left.gains', (slice(None), slice(1, None)),
     r'left.gains: expected shape \(12, 2, 3\), got \(12, 1, 3\)'),
])
def test_a_cut_array_is_named_not_the_intact_ones_after_it(saved, tmp_path, field, cut,
                                                           message):
    members = _members(saved)
    path = _rewrite(members, tmp_path / 'cut.npz', **{field: members[field][cut]})
    with pytest.raises(ModelFileError, match=message):
        load_model(path)


@pytest.mark.parametrize('updates, message', [
    ({'format': 'other'}, 'metadata.format'),
    ({'hands': ['left', 'up']}, 'metadata.hands'),
    ({'hands': ['left', 'right', 'right'][:0]}, 'metadata.hands'),
    ({'joint_names': []}, 'metadata.joint_names'),
    ({'fingerprint': 5}, 'metadata.fingerprint'),
])
def test_bad_metadata_is_refused(saved, tmp_path, updates, message):
    members = _members(saved)
    path = _rewrite(members, tmp_path / 'meta.npz', metadata=_with_metadata(members, **updates))
    with pytest.raises(ModelFileError, match=message):
        load_model(path)


def test_object_arrays_are_refused_without_unpickling(saved, tmp_path):
    members = _members(saved)
    path = _rewrite(members, tmp_path / 'pickled.npz',
                    **{'right.means': np.array([_Trap(), _Trap()], dtype=object)})
    with pytest.raises(ModelFileError, match='right.means: refused dtype object'):
        load_model(path)
    assert UNPICKLED == []
    # The trap is real: numpy would run it if allowed to unpickle.
    with np.load(path, allow_pickle=True) as archive:
        archive['right.means']
    assert UNPICKLED == [True, True]
    UNPICKLED.clear()


def test_an_oversized_header_is_refused_before_allocating(saved, tmp_path):
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {'descr': '<f8', 'fortran_order': False, 'shape': (2 ** 40, 2 ** 40)})
    path = tmp_path / 'huge.npz'
    with zipfile.ZipFile(saved) as source, zipfile.ZipFile(path, 'w') as target:
        for name in source.namelist():
            data = source.read(name)
            if name == 'right.means.npy':
                data = b'\x93NUMPY\x01\x00' + header.getvalue()[8:] + b'\0' * 64
            target.writestr(name, data)
    with pytest.raises(ModelFileError, match='right.means: header declares'):
        load_model(path)


def test_not_a_model_file_is_refused(tmp_path):
    with pytest.raises(ModelFileError, match='no such file'):
        load_model(tmp_path / 'missing.npz')
    text = tmp_path / 'text.npz'
    text.write_text('hello')
    with pytest.raises(ModelFileError, match='not a model file'):
        load_model(text)
    foreign = tmp_path / 'foreign.npz'
    np.savez(foreign, a=np.zeros(3))
    with pytest.raises(ModelFileError, match='metadata: missing'):
        load_model(foreign)


def _load_or_refuse(path):
    try:
        load_model(path)
    except ModelFileError:
        pass


@settings(max_examples=60, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=st.lists(st.tuples(st.floats(0, 1, exclude_max=True), st.integers(0, 255)),
                      min_size=1, max_size=8),
       cut=st.one_of(st.none(), st.floats(0, 1)))
def test_fuzzed_bytes_raise_nothing_but_model_file_error(saved, tmp_path, edits, cut):
    data = bytearray(saved.read_bytes())
    for where, byte in edits:
        data[int(where * len(data))] = byte
    if cut is not None:
        data = data[:int(cut * len(data))]
    path = tmp_path / 'fuzz.npz'
    path.write_bytes(bytes(data))
    _load_or_refuse(path)


ARRAYS = st.builds(
    # No string + str ufunc before numpy 2: U3 arrays stay empty strings.
    lambda dtype, shape: (np.zeros(shape, dtype=dtype) + 1 if dtype != 'U3'
                          else np.zeros(shape, dtype=dtype)),
    st.sampled_from(['f8', 'i8', 'u1', 'f4', '?', 'U3']),
    st.lists(st.integers(0, 4), min_size=0, max_size=3).map(tuple))


@settings(max_examples=60, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(field=st.sampled_from(sorted(_model().hands['right'].to_arrays())), value=ARRAYS)
def test_fuzzed_arrays_raise_nothing_but_model_file_error(saved, tmp_path, field, value):
    path = _rewrite(_members(saved), tmp_path / 'fuzz_array.npz', **{'right.' + field: value})
    _load_or_refuse(path)


@pytest.mark.parametrize('updates, field, message', [
    ({'feature_spec': {'groups': ['forearm'], 'colour': 'red'}}, 'metadata.feature_spec',
     r"unknown fields \['colour'\]"),
    ({'feature_spec': {'groups': ['forearm', 'hand']}}, 'metadata.feature_spec',
     'gives 6 hand features, the left hand has 3'),
    ({'feature_spec': {'groups': 'forearm'}}, 'metadata.feature_spec', 'groups'),
    ({'joint_names': {'left': ['lh_a', 'lh_b'], 'right': 'rh_a rh_b'}},
     'metadata.joint_names.right', 'list of 2 distinct non-empty strings'),
    ({'joint_names': {'left': ['lh_a', 'lh_b'], 'right': [['rh_a'], ['rh_b']]}},
     'metadata.joint_names.right', 'list of 2'),
    ({'joint_names': {'left': ['lh_a', 'lh_a'], 'right': ['rh_a', 'rh_b']}},
     'metadata.joint_names.left', 'distinct'),
    ({'joint_names': {'right': ['rh_a', 'rh_b']}}, 'metadata.joint_names.left', 'got None'),
    ({'hands': ['right', 'right']}, 'metadata.hands', 'distinct'),
])
def test_what_the_synthesis_node_uses_is_validated_at_load(saved, tmp_path, updates, field,
                                                           message):
    members = _members(saved)
    path = _rewrite(members, tmp_path / 'node.npz', metadata=_with_metadata(members, **updates))
    with pytest.raises(ModelFileError, match=message) as caught:
        load_model(path)
    assert caught.value.field == field
    assert str(caught.value).startswith(f'{path}: {field}: ')


def test_save_refuses_a_model_the_loader_would_refuse(tmp_path):
    model = _model()
    model.joint_names = {'left': ['lh_a'], 'right': ['rh_a', 'rh_b']}
    with pytest.raises(ValueError, match=r'model\.joint_names\.left: expected a list of 2'):
        save_model(model, tmp_path / 'x.npz')
    model = _model()
    model.feature_spec = {'features': ['wrist_orientation']}
    with pytest.raises(ValueError, match='model.feature_spec: .*unknown fields'):
        save_model(model, tmp_path / 'y.npz')


def test_the_model_names_its_hands_and_resolves_a_request(saved):
    model = load_model(saved)
    assert model.sides == ('left', 'right')
    assert model.resolve_hands('both') == ('both', None)
    assert model.resolve_hands('left') == ('left', None)
    del model.hands['left']
    assert model.sides == ('right',)
    hands, note = model.resolve_hands('both')
    assert hands == 'right' and 'only the right hand' in note
    with pytest.raises(ValueError, match="hands='left' but the model has only the right hand"):
        model.resolve_hands('left')
    with pytest.raises(ValueError, match="hands must be 'left', 'right' or 'both'"):
        model.resolve_hands('all')


def test_what_is_not_a_regular_file_is_refused_without_reading_it(tmp_path):
    with pytest.raises(ModelFileError, match=r'not a regular file \(a device'):
        load_model('/dev/zero')
    with pytest.raises(ModelFileError, match=r'not a regular file \(a directory\)'):
        load_model(tmp_path)
    fifo = tmp_path / 'model.fifo'
    os.mkfifo(fifo)
    # Nobody writes to the FIFO: a loader that opened it for reading would wait forever.
    with pytest.raises(ModelFileError, match=r'not a regular file \(a FIFO\)'):
        load_model(fifo)


def _write_zip(path, members):
    """Write a zip by hand: members are (name, method, compressed bytes, size, crc)."""
    with open(path, 'wb') as stream:
        directory = b''
        for name, method, data, size, crc in members:
            offset = stream.tell()
            fields = struct.pack('<HHHHHIII', 20, 0, method, 0, 0x21, crc, len(data), size)
            stream.write(b'PK\x03\x04' + fields + struct.pack('<HH', len(name), 0))
            stream.write(name.encode() + data)
            directory += (b'PK\x01\x02' + struct.pack('<H', 20) + fields +
                          struct.pack('<HHHHHII', len(name), 0, 0, 0, 0, 0, offset) +
                          name.encode())
        start = stream.tell()
        stream.write(directory)
        stream.write(b'PK\x05\x06' + struct.pack('<HHHHIIH', 0, 0, len(members),
                                                 len(members), len(directory), start, 0))


def test_a_zip_bomb_is_refused_from_its_directory_with_small_memory(saved, tmp_path):
    # right.means declared as 2^27 float64 zeros (1 GiB), deflated to a few megabytes. After a
    # full flush deflate restarts, so one compressed chunk of zeros repeats verbatim.
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {'descr': '<f8', 'fortran_order': False, 'shape': (2 ** 27,)})
    chunk = 1 << 24
    compressor = zlib.compressobj(1, zlib.DEFLATED, -15)
    head = compressor.compress(header.getvalue()) + compressor.flush(zlib.Z_FULL_FLUSH)
    zeros = compressor.compress(bytes(chunk)) + compressor.flush(zlib.Z_FULL_FLUSH)
    data = head + zeros * (2 ** 30 // chunk) + compressor.flush(zlib.Z_FINISH)
    members = []
    with zipfile.ZipFile(saved) as source:
        for info in source.infolist():
            if info.filename != 'right.means.npy':
                raw = source.read(info.filename)
                members.append((info.filename, 0, raw, len(raw), zlib.crc32(raw)))
    # The CRC is never reached: the sizes in the directory are refused first.
    members.append(('right.means.npy', 8, data, len(header.getvalue()) + 2 ** 30, 0))
    path = tmp_path / 'bomb.npz'
    _write_zip(path, members)
    assert path.stat().st_size < 8 * 1024 ** 2 < MAX_MODEL_BYTES < 2 ** 30
    tracemalloc.start()
    try:
        with pytest.raises(ModelFileError, match=r'right\.means: declares .* over the bound'):
            load_model(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 32 * 1024 ** 2
    # The same file is readable as a zip up to that member: the bound is what refused it.
    with zipfile.ZipFile(path) as archive:
        assert archive.getinfo('right.means.npy').file_size > 2 ** 30


def test_the_size_bound_applies_to_the_file_and_to_the_arrays_together(saved):
    size = saved.stat().st_size
    with pytest.raises(ModelFileError, match='exceeds the bound'):
        load_model(saved, max_bytes=size - 1)
    with zipfile.ZipFile(saved) as archive:
        declared = sum(info.file_size for info in archive.infolist())
    assert load_model(saved, max_bytes=max(size, declared)).sides == ('left', 'right')


def test_members_outside_the_schema_are_refused(saved, tmp_path):
    members = _members(saved)
    path = _rewrite(members, tmp_path / 'extra.npz', **{'right.colour': np.zeros(3)})
    with pytest.raises(ModelFileError, match=r'right\.colour\.npy: unexpected member'):
        load_model(path)
    path = _rewrite(members, tmp_path / 'side.npz', **{'middle.means': np.zeros(3)})
    with pytest.raises(ModelFileError, match='middle.means.npy: unexpected member'):
        load_model(path)


def test_deeply_nested_metadata_is_a_model_file_error(saved, tmp_path):
    members = _members(saved)
    deep = ('[' * 100000 + ']' * 100000).encode()
    path = _rewrite(members, tmp_path / 'deep.npz',
                    metadata=np.frombuffer(deep, dtype=np.uint8))
    with pytest.raises(ModelFileError, match='metadata: invalid JSON'):
        load_model(path)


JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-3, 2 ** 70) | st.floats(allow_nan=False) |
    st.text(max_size=6) | st.sampled_from(['left', 'right', 'forearm', 'lh_a', 'groups']),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(
        st.sampled_from(['left', 'right', 'groups', 'weights', 'smoothing', 'rate', 'x']),
        inner, max_size=4),
    max_leaves=12)


@settings(max_examples=40, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(['hands', 'feature_spec', 'joint_names', 'format_version',
                            'fingerprint', 'metadata']), value=JSON)
def test_fuzzed_metadata_raises_nothing_but_model_file_error(saved, tmp_path, key, value):
    members = _members(saved)
    path = _rewrite(members, tmp_path / 'fuzz_meta.npz',
                    metadata=_with_metadata(members, **{key: value}))
    _load_or_refuse(path)


@settings(max_examples=60, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(member=st.sampled_from(['right.means.npy', 'left.gains.npy', 'metadata.npy']),
       dtype=st.sampled_from(['<f8', '|u1', '<i8', '<U4']),
       shape=st.lists(st.integers(0, 2 ** 40), max_size=3).map(tuple),
       payload=st.integers(0, 256), max_bytes=st.integers(0, 2 * MAX_MODEL_BYTES))
def test_fuzzed_declared_sizes_raise_nothing_but_model_file_error(saved, tmp_path, member,
                                                                  dtype, shape, payload,
                                                                  max_bytes):
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {'descr': dtype, 'fortran_order': False, 'shape': shape})
    path = tmp_path / 'fuzz_size.npz'
    with zipfile.ZipFile(saved) as source, zipfile.ZipFile(path, 'w') as target:
        for name in source.namelist():
            data = source.read(name)
            if name == member:
                data = header.getvalue() + bytes(payload)
            target.writestr(name, data)
    tracemalloc.start()
    try:
        try:
            load_model(path, max_bytes=max_bytes)
        except ModelFileError:
            pass
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 32 * 1024 ** 2


def test_the_documented_schema_is_the_one_the_loader_checks():
    text = (Path(__file__).resolve().parents[1] / 'docs' / 'interfaces.md').read_text()
    begin = text.index('<!-- model-file-schema:begin')
    block = text[text.index('\n', begin) + 1:text.index('<!-- model-file-schema:end -->')]
    assert block == schema_markdown(), (
        'docs/interfaces.md: replace the model-file-schema block with the output of '
        'finger_synth.learn.model_schema.schema_markdown():\n' + schema_markdown())
