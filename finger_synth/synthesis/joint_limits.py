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

"""Joint limits read from a URDF, to clip the synthesised finger angles to what the hand allows."""

from pathlib import Path
import xml.etree.ElementTree as ElementTree

LIMITED_TYPES = ('revolute', 'prismatic')


class UrdfLimitError(ValueError):
    """A URDF that cannot be read for joint limits; the message names the file and joint."""


def read_joint_limits(path) -> dict:
    """
    Return {joint name: (lower, upper)} for every limited joint in the URDF at ``path``.

    Units are the URDF's (radians for revolute joints). Raises UrdfLimitError naming the file
    (and joint) for an unreadable file, bad XML or a limit that is not a number or is empty.
    """
    path = Path(path)
    try:
        root = ElementTree.parse(path).getroot()
    except OSError as error:
        raise UrdfLimitError(f'{path}: cannot read: {error.strerror or error}') from error
    except ElementTree.ParseError as error:
        raise UrdfLimitError(f'{path}: not valid XML: {error}') from error
    limits = {}
    for joint in root.iter('joint'):
        if joint.get('type') not in LIMITED_TYPES:
            continue
        name = joint.get('name', '')
        limit = joint.find('limit')
        if limit is None:
            raise UrdfLimitError(f'{path}: joint {name!r}: {joint.get("type")} joint without '
                                 '<limit>')
        try:
            lower = float(limit.get('lower', '0'))
            upper = float(limit.get('upper', '0'))
        except ValueError as error:
            raise UrdfLimitError(f'{path}: joint {name!r}: limit is not a number: '
                                 f'{error}') from error
        if not lower <= upper:
            raise UrdfLimitError(f'{path}: joint {name!r}: lower {lower} > upper {upper}')
        limits[name] = (lower, upper)
    return limits
