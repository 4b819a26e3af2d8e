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
The model file's schema, declared once: each array's name, dtype, shape rule and value rule.

:meth:`HierarchicalHMM.to_arrays` writes the fields listed here, :meth:`from_arrays` reads and
checks them with :func:`read_arrays`, :mod:`~finger_synth.learn.model_file` refuses members
that are not in it, and the table in ``docs/interfaces.md`` is :func:`schema_markdown`'s
output (a test holds the two equal).

Shape symbols: H hand features, K sub-models, S frame-states (the sum of ``submodel_length``),
D = H + F joint features, F finger features, P the N_PHASES phases (bound by the caller). A shape
given per value of a hyperparameter (``covariance_type``, ``gain_type``) is chosen by it.
"""

from dataclasses import dataclass
import typing

import numpy as np

# Phases P1..P5 of the segmentation and the HHMM's top level (the shape symbol P).
N_PHASES = 5
# Rows and distributions summing to 1 within this are accepted as stochastic.
STOCHASTIC_TOLERANCE = 1e-6
_KIND_NAMES = {'iu': 'int64', 'f': 'float64', 'U': 'str'}


@dataclass(frozen=True)
class ArrayField:
    """
    One array of a hand in the model file.

    Attributes
    ----------
    name
        field name (the member is ``<side>.<name>.npy``).
    kind
        numpy dtype kinds accepted on load: ``'iu'`` (written as int64), ``'f'`` (float64) or
        ``'U'`` (unicode).
    shape
        tuple of ints and symbols, or a dict from the value of hyperparameter ``by`` to such
        tuples.
    rule
        the value rule, as the docs state it.
    by
        the hyperparameter that selects the shape, or ''.
    optional
        may be absent.
    finite
        NaN and infinities refused (float fields).
    check
        callable(value, dims) raising ValueError (without the field name) on a bad value, or
        None.
    bind
        callable(value, dims) adding the symbols this field's value defines, or None.

    """

    name: str
    kind: str
    shape: typing.Any
    rule: str = ''
    by: str = ''
    optional: bool = False
    finite: bool = True
    check: typing.Any = None
    bind: typing.Any = None

    @property
    def dtype(self):
        """Return the dtype the writer stores (int64, float64 or str)."""
        return _KIND_NAMES[self.kind]

    def shape_for(self, variants):
        """Return the shape tuple, chosen by ``variants[self.by]`` when it depends on it."""
        return self.shape[variants[self.by]] if self.by else self.shape


def _bind_hand(value, dims):
    dims['H'] = int(value)


def _check_lengths(value, dims):
    if value.shape[0] < 1 or np.any(value < 1):
        raise ValueError(f'need K >= 1 entries all >= 1, got {value}')


def _bind_states(value, dims):
    dims['S'] = int(value.sum())


def _check_phases(value, dims):
    if np.any(value >= dims['P']) or np.any(value < 0):
        raise ValueError(f'values must be 0..{dims["P"] - 1}')


def _check_startprob(value, dims):
    if np.any(value < 0) or abs(value.sum() - 1.0) > STOCHASTIC_TOLERANCE:
        raise ValueError('must be >= 0 and sum to 1')


def _check_share(value, dims):
    if not 0.0 <= float(value) <= 1.0:
        raise ValueError('must be in [0, 1]')


def _check_width(value, dims):
    if value.shape[1] <= dims['H']:
        raise ValueError(f'{value.shape[1]} columns, need more than '
                         f'n_hand_features={dims["H"]}')


def _bind_fingers(value, dims):
    dims['F'] = dims['D'] - dims['H']


def _check_positive_definite(value, dims):
    if value.ndim == 2:
        if np.any(value <= 0):
            raise ValueError('diagonal variances must be > 0')
        return
    if not np.allclose(value, np.swapaxes(value, -1, -2)):
        raise ValueError('matrices must be symmetric')
    try:
        np.linalg.cholesky(value)
    except np.linalg.LinAlgError:
        raise ValueError('matrices must be positive definite') from None


# Hyperparameters first: they choose the shapes of the fitted arrays.
HYPERPARAMETER_ARRAYS = (
    ArrayField('n_hand_features', 'iu', (), 'H >= 1', bind=_bind_hand),
    ArrayField('phase_transitions', 'f', ('P', 'P'),
               'entries >= 0, rows sum to 1 (the fitted `transmat_`)'),
    ArrayField('self_transition', 'f', (), 'in (0, 1)'),
    ArrayField('exit_probability', 'f', (), 'in (0, 1]; NaN: `1 - self_transition`',
               finite=False),
    ArrayField('reg_abs', 'f', (), '>= 0'),
    ArrayField('reg_rel', 'f', (), '>= 0'),
    ArrayField('covariance_type', 'U', (), "'full', 'diag', 'tied' or 'tied_phase'"),
    ArrayField('gain_type', 'U', (), "'state' or 'submodel'"),
)
FITTED_ARRAYS = (
    ArrayField('submodel_length', 'iu', ('K',), 'all >= 1; S is their sum',
               check=_check_lengths, bind=_bind_states),
    ArrayField('submodel_phase', 'iu', ('K',), '0..4 (P1..P5)', check=_check_phases),
    ArrayField('submodel_cluster', 'iu', ('K',), 'cluster index within the phase'),
    ArrayField('submodel_label', 'U', ('K',), "gesture class, '' when unlabelled"),
    ArrayField('startprob', 'f', ('K',), '>= 0, sums to 1', check=_check_startprob),
    ArrayField('means', 'f', ('S', 'D'), 'D > H; F = D - H', check=_check_width,
               bind=_bind_fingers),
    ArrayField('hand_covariances', 'f',
               {'full': ('S', 'H', 'H'), 'diag': ('S', 'H'), 'tied': ('K', 'H', 'H'),
                'tied_phase': ('P', 'H', 'H')},
               'symmetric positive definite (diag: variances > 0)', by='covariance_type',
               check=_check_positive_definite),
    ArrayField('gains', 'f', {'state': ('S', 'F', 'H'), 'submodel': ('K', 'F', 'H')},
               'finger mean of state j: `offsets[j] + gains[g] @ h`', by='gain_type'),
    ArrayField('offsets', 'f', ('S', 'F'), 'regression offsets (eq. 6)'),
    ArrayField('covariances', 'f', ('S', 'D', 'D'), 'regularised joint covariances',
               optional=True),
    ArrayField('readout_gain', 'f', ('F', 'H'),
               'ridge read-out of the fingers: `readout_offset + readout_gain @ h`',
               optional=True),
    ArrayField('readout_offset', 'f', ('F',), 'ridge read-out offset (radians)',
               optional=True),
    ArrayField('readout_share', 'f', (),
               "in [0, 1]: the ridge read-out's share of the output learned in training "
               '(`readout_blend` -1)', optional=True, check=_check_share),
)
HAND_ARRAYS = HYPERPARAMETER_ARRAYS + FITTED_ARRAYS
HAND_FIELDS = frozenset(field.name for field in HAND_ARRAYS)


@dataclass(frozen=True)
class MetadataField:
    """One key of the model file's JSON metadata document (member `metadata.npy`)."""

    name: str
    kind: type
    rule: str


METADATA_FIELDS = (
    MetadataField('format', str, "`'finger_synth.model'`"),
    MetadataField('format_version', int, 'this finger_synth reads 1'),
    MetadataField('hands', list, "distinct sides among 'left', 'right', at least one; a "
                  'member `<side>.<field>.npy` for each field above'),
    MetadataField('feature_spec', dict, '`HandFeatureSpec.to_dict()`, no unknown fields; '
                  "its `n_features` equals every hand's H"),
    MetadataField('skeleton_mapping', dict, 'the mocap mapping used in training'),
    MetadataField('joint_names', dict, 'for every hand, its F distinct joint names'),
    MetadataField('training_params', dict, '`TrainingParams.to_dict()`'),
    MetadataField('fingerprint', str, 'digest of the training data'),
    MetadataField('metadata', dict, "anything JSON-able (`'summary'`: table 1)"),
)


def field_shape(name, dims, variants):
    """
    Return the shape of hand array ``name`` for given symbols and hyperparameters.

    Parameters
    ----------
    name
        a field of HAND_ARRAYS.
    dims
        symbol -> int (H, K, S, D, F, P).
    variants
        hyperparameter name -> value (``covariance_type``, ``gain_type``).

    Returns
    -------
    tuple of ints.

    """
    field = next(f for f in HAND_ARRAYS if f.name == name)
    return tuple(dims[s] if isinstance(s, str) else s for s in field.shape_for(variants))


def read_arrays(fields, arrays, dims, variants=None):
    """
    Take the given fields out of ``arrays``, checked against the schema.

    Parameters
    ----------
    fields
        ArrayFields, in schema order (symbols are bound as they are met).
    arrays
        mapping name -> array-like.
    dims
        symbol -> int bound so far (updated).
    variants
        hyperparameter name -> value, for shapes chosen by one.

    Returns
    -------
    dict name -> ndarray (optional fields that are absent are left out).

    Raises
    ------
    ValueError: a missing field, wrong dtype, wrong shape or bad value; the message starts with
        the field name.

    """
    out = {}
    bound_by = {}  # symbol -> the field whose shape or value bound it
    for field in fields:
        if field.name not in arrays:
            if field.optional:
                continue
            raise ValueError(f'{field.name}: missing')
        value = np.asarray(arrays[field.name])
        if value.dtype.kind not in field.kind:
            raise ValueError(f'{field.name}: expected dtype kind {field.kind!r} '
                             f'({field.dtype}), got {value.dtype}')
        shape = field.shape_for(variants or {})
        if value.ndim != len(shape):
            raise ValueError(f'{field.name}: expected {len(shape)} dimensions, got shape '
                             f'{value.shape}')
        for symbol, size in zip(shape, value.shape):
            if isinstance(symbol, str) and symbol not in dims:
                dims[symbol] = size
                bound_by[symbol] = field.name
        expected = tuple(dims[s] if isinstance(s, str) else s for s in shape)
        if value.shape != expected:
            _blame_the_binder(field, value.shape, shape, fields, arrays, dims, bound_by,
                              variants or {})
            raise ValueError(f'{field.name}: expected shape {expected}, got {value.shape}')
        if field.finite and value.dtype.kind == 'f' and not np.all(np.isfinite(value)):
            raise ValueError(f'{field.name}: contains NaN or infinite values')
        try:
            if field.check is not None:
                field.check(value, dims)
        except ValueError as error:
            raise ValueError(f'{field.name}: {error}') from None
        if field.bind is not None:
            before = set(dims)
            field.bind(value, dims)
            bound_by.update((symbol, field.name) for symbol in set(dims) - before)
        out[field.name] = value
    return out


def _blame_the_binder(field, got, shape, fields, arrays, dims, bound_by, variants):
    """
    Raise ValueError naming the array that bound a symbol, when the arrays after it outvote it.

    A column cut from ``means`` binds a wrong F, and every later array with F would be blamed
    in turn; when ``field`` and at least one later array agree on a size the binder does not
    give, the binder is the one at fault. Returns when no symbol is outvoted.
    """
    later = fields[fields.index(field):]
    for symbol, size in zip(shape, got):
        if not isinstance(symbol, str) or dims[symbol] == size or symbol not in bound_by:
            continue
        votes = []
        for other in later:
            other_shape = other.shape_for(variants)
            value = arrays.get(other.name)
            if symbol not in other_shape or value is None or \
                    np.ndim(value) != len(other_shape):
                continue
            votes.append((other.name, np.shape(value)[other_shape.index(symbol)]))
        if len(votes) >= 2 and all(v == size for _, v in votes):
            binder = bound_by[symbol]
            raise ValueError(
                f'{binder}: its shape {np.shape(arrays[binder])} gives {symbol}={dims[symbol]}, '
                f'but {", ".join(name for name, _ in votes)} have {symbol}={size}')


def _shape_text(field):
    def one(shape):
        return '(' + ', '.join(str(s) for s in shape) + (',)' if len(shape) == 1 else ')')
    if not field.by:
        return one(field.shape)
    return '; '.join(f'{key}: {one(shape)}' for key, shape in field.shape.items())


def schema_markdown():
    """
    Return the Markdown tables of the model file's arrays and metadata (docs/interfaces.md).

    Returns
    -------
    str, two tables.

    """
    lines = ['| array `<side>.<name>` | dtype | shape | rule |', '|---|---|---|---|']
    for field in HAND_ARRAYS:
        note = ' (optional)' if field.optional else ''
        by = f' by `{field.by}`' if field.by else ''
        lines.append(f'| `{field.name}`{note} | {field.dtype} | {_shape_text(field)}{by} | '
                     f'{field.rule} |')
    lines += ['', '| metadata key | JSON type | rule |', '|---|---|---|']
    names = {dict: 'object', list: 'array', str: 'string', int: 'integer'}
    for field in METADATA_FIELDS:
        lines.append(f'| `{field.name}` | {names[field.kind]} | {field.rule} |')
    return '\n'.join(lines) + '\n'
