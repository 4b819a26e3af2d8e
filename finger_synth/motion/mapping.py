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
Skeleton mapping: canonical roles (root, wrists, finger joints, ...) onto a file's joint names.

Roles end in ``_l`` / ``_r`` for the performer's left and right. Finger roles are
``<finger><k>_<side>`` with finger in ``thumb, index, middle, ring, little`` and k in 1..3:
for the thumb 1 = CMC, 2 = MCP, 3 = IP; for the other fingers 1 = MCP, 2 = PIP, 3 = DIP.
The optional ``<finger>_tip_<side>`` role names a joint at the fingertip (Mixamo's
``Thumb4``); without it the tip is the End Site of joint 3 when the file has one.

A mapping comes from a preset (``'vicon'``: Vicon / MotionBuilder / HumanIK naming as in the
datasets of Joerg et al., Talking With Hands, BEAT, ZeroEGGS; ``'mixamo'``), from a YAML file,
or is detected from the joint names. Names match case-insensitively after dropping any
namespace prefix (``Char:``, ``mixamorig:``). The YAML file is either a flat ``role: joint``
table or::

    preset: vicon          # optional: start from a preset, then override
    up_axis: y             # optional, default y (BVH habit); x, y, z, -x, -y or -z
    forward_axis: z        # optional, default z: the way the character faces at rest
    joints:
      wrist_l: L_Wrist
"""

import argparse
import dataclasses
import os
import re

from finger_synth.motion.sides import check_side, ROLE_SUFFIX
import numpy as np
import yaml

FINGERS = ('thumb', 'index', 'middle', 'ring', 'little')

BODY_ROLES = ('root', 'spine', 'neck', 'head', 'shoulder_l', 'elbow_l', 'wrist_l', 'shoulder_r',
              'elbow_r', 'wrist_r')
FINGER_ROLES = tuple(f'{finger}{k}_{s}' for s in ('l', 'r') for finger in FINGERS
                     for k in (1, 2, 3))
TIP_ROLES = tuple(f'{finger}_tip_{s}' for s in ('l', 'r') for finger in FINGERS)
OPTIONAL_ROLES = ('chest', 'clavicle_l', 'clavicle_r', 'hip_l', 'hip_r', 'knee_l', 'knee_r',
                  'ankle_l', 'ankle_r', 'foot_l', 'foot_r') + TIP_ROLES
REQUIRED_ROLES = BODY_ROLES + FINGER_ROLES
ROLES = REQUIRED_ROLES + OPTIONAL_ROLES

_AXIS_NAMES = ('x', 'y', 'z', '-x', '-y', '-z')


class MappingError(ValueError):
    """A mapping that cannot be resolved; the message lists what is missing or wrong."""


def _side_names(side_word, finger_word):
    """Return role -> candidate base names of one side for the Vicon-like naming."""
    s = 'l' if side_word == 'Left' else 'r'
    table = {
        f'clavicle_{s}': (f'{side_word}Shoulder',),
        f'shoulder_{s}': (f'{side_word}Arm',),
        f'elbow_{s}': (f'{side_word}ForeArm',),
        f'wrist_{s}': (f'{side_word}Hand',),
        f'hip_{s}': (f'{side_word}UpLeg',),
        f'knee_{s}': (f'{side_word}Leg',),
        f'ankle_{s}': (f'{side_word}Foot',),
        f'foot_{s}': (f'{side_word}ToeBase', f'{side_word}Toe'),
    }
    for finger, words in finger_word.items():
        for k in (1, 2, 3):
            table[f'{finger}{k}_{s}'] = tuple(f'{side_word}Hand{w}{k}' for w in words)
        table[f'{finger}_tip_{s}'] = tuple(f'{side_word}Hand{w}4' for w in words)
    return table


def _preset(finger_word):
    table = {
        'root': ('Hips', 'Pelvis'),
        'spine': ('Spine', 'Spine1', 'Spine01'),
        'chest': ('Spine3', 'Spine2', 'Chest', 'UpperChest', 'Spine1'),
        'neck': ('Neck', 'Neck1'),
        'head': ('Head',),
    }
    table.update(_side_names('Left', finger_word))
    table.update(_side_names('Right', finger_word))
    return table


PRESETS = {
    # Vicon / MotionBuilder / HumanIK naming: LeftArm, LeftForeArm, LeftHand, LeftHandThumb1..3,
    # LeftHandIndex1..3, ..., LeftHandPinky1..3 (some exporters spell it Little).
    'vicon': _preset({'thumb': ('Thumb',), 'index': ('Index',), 'middle': ('Middle',),
                      'ring': ('Ring',), 'little': ('Pinky', 'Little')}),
    # Mixamo: the same base names under a 'mixamorig:' namespace, Thumb1..4 with 4 the tip.
    'mixamo': _preset({'thumb': ('Thumb',), 'index': ('Index',), 'middle': ('Middle',),
                       'ring': ('Ring',), 'little': ('Pinky',)}),
}
_PRESET_NAMESPACE = {'mixamo': re.compile(r'^mixamorig\d*$', re.IGNORECASE)}


def _base_name(name):
    """Drop a namespace prefix ('Char:LeftHand' -> 'LeftHand'), fold case."""
    return name.rsplit(':', 1)[-1].strip().lower()


def _namespace(name):
    return name.rsplit(':', 1)[0] if ':' in name else ''


def _check_axis(value, field, source):
    axis = str(value).strip().lower().replace('+', '')
    if axis not in _AXIS_NAMES:
        raise MappingError(f'{source}: {field} must be one of {", ".join(_AXIS_NAMES)}, '
                           f'got {value!r}')
    return axis


def axis_vector(axis):
    """Return the unit vector (3,) of an axis name ('x', '-z', ...)."""
    axis = str(axis).strip().lower().replace('+', '')
    if axis not in _AXIS_NAMES:
        raise ValueError(f'axis must be one of {_AXIS_NAMES}, got {axis!r}')
    out = np.zeros(3)
    out['xyz'.index(axis[-1])] = -1.0 if axis.startswith('-') else 1.0
    return out


@dataclasses.dataclass
class SkeletonMapping:
    """
    Roles of one skeleton's joints.

    Attributes
    ----------
    joints : dict[str, str]
        Role -> joint name in ``skeleton``.
    skeleton : finger_synth.motion.bvh.Skeleton
        The skeleton the names belong to.
    preset : str or None
        The preset it came from ('vicon', 'mixamo'), or None for a user mapping.
    up_axis, forward_axis : str
        Mocap world up axis and the character's facing direction at rest ('y', '-z', ...).

    """

    joints: dict
    skeleton: object
    preset: str = None
    up_axis: str = 'y'
    forward_axis: str = 'z'

    def has(self, role):
        """Return True if ``role`` is mapped."""
        return role in self.joints

    def name_of(self, role):
        """Return the joint name of ``role``; MappingError if it is not mapped."""
        try:
            return self.joints[role]
        except KeyError:
            raise MappingError(f'role {role!r} is not mapped') from None

    def index_of(self, role):
        """Return the skeleton joint index of ``role``; MappingError if it is not mapped."""
        return self.skeleton.index(self.name_of(role))

    def finger_indices(self, side, finger):
        """
        Return the joint indices of a finger's three joints.

        Parameters
        ----------
        side : str
            'left' or 'right'.
        finger : str
            One of FINGERS.

        Returns
        -------
        tuple[int, int, int]
            Joint 1, 2, 3 (thumb: CMC, MCP, IP; others: MCP, PIP, DIP).

        """
        s = _side_suffix(side)
        if finger not in FINGERS:
            raise ValueError(f'finger must be one of {FINGERS}, got {finger!r}')
        return tuple(self.index_of(f'{finger}{k}_{s}') for k in (1, 2, 3))

    def tip(self, side, finger):
        """
        Locate a fingertip relative to a joint.

        Parameters
        ----------
        side : str
            'left' or 'right'.
        finger : str
            One of FINGERS.

        Returns
        -------
        (int, np.ndarray of shape (3,)) or None
            ``(j, offset)``: the tip is at ``p_j + R_j offset`` (global position and rotation
            of joint j, offset in metres); None when the skeleton has neither a tip joint nor
            an End Site after joint 3.

        """
        s = _side_suffix(side)
        role = f'{finger}_tip_{s}'
        if role in self.joints:
            j = self.index_of(role)
            return int(self.skeleton.parents[j]), self.skeleton.offsets[j].copy()
        last = self.index_of(f'{finger}3_{s}')
        if last in self.skeleton.end_sites:
            return last, self.skeleton.end_sites[last].copy()
        return None

    def up_vector(self):
        """Return the world up direction, (3,) unit vector."""
        return axis_vector(self.up_axis)

    def forward_vector(self):
        """Return the character's rest facing direction, (3,) unit vector."""
        return axis_vector(self.forward_axis)

    def to_dict(self):
        """Return a JSON-friendly dict (joints, preset, up_axis, forward_axis)."""
        return {'joints': dict(self.joints), 'preset': self.preset, 'up_axis': self.up_axis,
                'forward_axis': self.forward_axis}


def _side_suffix(side):
    check_side(side)
    return ROLE_SUFFIX[side]


def _match_preset(name, skeleton):
    """Return (role -> joint name, ambiguities) for preset ``name`` on ``skeleton``."""
    table = PRESETS[name]
    by_base = {}
    for joint in skeleton.names:
        by_base.setdefault(_base_name(joint), []).append(joint)
    found, ambiguous, used = {}, [], set()
    for role, candidates in table.items():
        for candidate in candidates:
            joints = [j for j in by_base.get(candidate.lower(), []) if j not in used]
            if len(joints) > 1:
                ambiguous.append(f'{role} ({", ".join(joints)})')
            if joints:
                found[role] = joints[0]
                used.add(joints[0])
                break
    if 'chest' in found and found['chest'] == found.get('spine'):
        del found['chest']
    return found, ambiguous


def _check_complete(joints, required, source, skeleton):
    missing = [r for r in required if r not in joints]
    absent = [f'{r} -> {n!r}' for r, n in joints.items() if n not in skeleton.names]
    problems = []
    if missing:
        problems.append(f'missing roles: {", ".join(missing)}')
    if absent:
        problems.append(f'joints not in the skeleton: {", ".join(absent)}')
    if problems:
        raise MappingError(f'{source}: ' + '; '.join(problems))
    names = list(joints.values())
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise MappingError(f'{source}: joints mapped to more than one role: {", ".join(twice)}')


def _from_preset(name, skeleton, required):
    found, ambiguous = _match_preset(name, skeleton)
    if ambiguous:
        raise MappingError(f'preset {name!r}: ambiguous joint names for ' + '; '.join(ambiguous))
    _check_complete(found, required, f'preset {name!r}', skeleton)
    return SkeletonMapping(found, skeleton, preset=name)


def detect_preset(skeleton):
    """
    Guess the naming preset of a skeleton from its joint names.

    Parameters
    ----------
    skeleton : finger_synth.motion.bvh.Skeleton
        The skeleton to look at.

    Returns
    -------
    str or None
        'mixamo' when the joints live in a ``mixamorig`` namespace, 'vicon' when the Vicon
        names match at least the body roles, else None.

    """
    namespaces = {_namespace(n) for n in skeleton.names}
    pattern = _PRESET_NAMESPACE['mixamo']
    if any(pattern.match(ns) for ns in namespaces):
        return 'mixamo'
    found, _ = _match_preset('vicon', skeleton)
    if all(r in found for r in BODY_ROLES):
        return 'vicon'
    return None


def _load_yaml(path, skeleton, required):
    source = os.fspath(path)
    try:
        with open(source, encoding='utf-8') as stream:
            doc = yaml.safe_load(stream)
    except OSError as exc:
        raise MappingError(f'{source}: cannot read: {exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f'{source}:{mark.line + 1}' if mark is not None else source
        raise MappingError(f'{where}: not valid YAML: {getattr(exc, "problem", exc)}') from None
    except UnicodeDecodeError:
        raise MappingError(f'{source}: not UTF-8 text') from None
    if not isinstance(doc, dict):
        raise MappingError(f'{source}: expected a mapping of role: joint name')
    return _from_dict(doc, skeleton, required, source)


def _from_dict(doc, skeleton, required, source):
    doc = dict(doc)
    preset = doc.pop('preset', None)
    up_axis = _check_axis(doc.pop('up_axis', 'y'), 'up_axis', source)
    forward_axis = _check_axis(doc.pop('forward_axis', 'z'), 'forward_axis', source)
    if 'joints' in doc:
        table = doc.pop('joints')
        if not isinstance(table, dict):
            raise MappingError(f'{source}: joints must be a mapping of role: joint name')
        if doc:
            raise MappingError(f'{source}: unknown keys {", ".join(map(str, doc))}')
    else:
        table = doc
    unknown = [str(r) for r in table if r not in ROLES]
    if unknown:
        raise MappingError(f'{source}: unknown roles {", ".join(unknown)} '
                           f'(roles are: {", ".join(ROLES)})')
    bad = [str(r) for r, n in table.items() if not isinstance(n, str) or not n]
    if bad:
        raise MappingError(f'{source}: joint name must be a string for {", ".join(bad)}')
    joints = {}
    if preset is not None:
        if preset not in PRESETS:
            raise MappingError(f'{source}: unknown preset {preset!r} '
                               f'(presets: {", ".join(PRESETS)})')
        joints, _ = _match_preset(preset, skeleton)
        joints = {r: n for r, n in joints.items() if r not in table}
    joints.update(table)
    _check_complete(joints, required, source, skeleton)
    return SkeletonMapping(joints, skeleton, preset=None, up_axis=up_axis,
                           forward_axis=forward_axis)


def resolve_mapping(spec, skeleton, required=REQUIRED_ROLES):
    """
    Map canonical roles onto a skeleton's joints.

    Parameters
    ----------
    spec : None, str, os.PathLike, dict or SkeletonMapping
        None detects the preset from the joint names; a preset name ('vicon', 'mixamo'); a
        path to a YAML file; a dict in the YAML layout (as ``SkeletonMapping.to_dict()``
        gives); or a mapping, checked against ``skeleton``.
    skeleton : finger_synth.motion.bvh.Skeleton
        The skeleton whose joint names are mapped.
    required : iterable of str
        Roles that must be mapped (default: body and the 15 finger roles per hand).

    Returns
    -------
    SkeletonMapping

    Raises
    ------
    MappingError
        Unknown preset or file, undetectable naming, or missing roles (all listed).

    """
    required = tuple(required)
    unknown = [r for r in required if r not in ROLES]
    if unknown:
        raise ValueError(f'unknown roles in required: {unknown}')
    if isinstance(spec, SkeletonMapping):
        spec = spec.to_dict()
    if spec is None:
        preset = detect_preset(skeleton)
        if preset is None:
            found, _ = _match_preset('vicon', skeleton)
            missing = [r for r in required if r not in found]
            raise MappingError('cannot detect the joint naming (known presets: '
                               f'{", ".join(PRESETS)}); with the Vicon names, missing roles: '
                               f'{", ".join(missing)}; give a YAML mapping')
        return _from_preset(preset, skeleton, required)
    if isinstance(spec, dict):
        mapping = _from_dict(spec, skeleton, required, 'mapping')
        mapping.preset = spec.get('preset')
        return mapping
    if isinstance(spec, str) and spec in PRESETS:
        return _from_preset(spec, skeleton, required)
    check_spec(spec)
    return _load_yaml(spec, skeleton, required)


def check_spec(spec):
    """
    Raise MappingError unless ``spec`` is a preset name or the path of an existing file.

    What :func:`resolve_mapping` would refuse of a name alone, without a skeleton: a command
    checks its ``--skeleton`` with it before it reads any take.
    """
    if isinstance(spec, str) and spec in PRESETS:
        return
    if not (isinstance(spec, (str, os.PathLike)) and os.path.isfile(spec)):
        raise MappingError(f'{spec!r} is neither a preset ({", ".join(PRESETS)}) nor a YAML '
                           'file')


def mapping_argument(text):
    """
    Return ``text``, an argparse ``type=`` for ``--skeleton``: see :func:`check_spec`.

    It raises argparse.ArgumentTypeError, so argparse names the option in a usage error
    (exit 2) before any take is read.
    """
    try:
        check_spec(text)
    except MappingError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return text
