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
``python -m finger_synth rviz-config``: the RViz config for one body's hands.

RViz's RobotModel looks up every URDF link as ``<TF Prefix>/<link>``; robot_state_publisher
runs with ``frame_prefix`` ``body_<id>/``, so the display must carry ``TF Prefix``
``body_<id>`` or RViz finds none of the hand links. The launch files call this command (as
the console script ``finger_synth_rviz_config``) through ``$(command ...)`` and hand the path
it prints to ``rviz2 -d``.
"""

import os
from pathlib import Path
import sys
import tempfile

from finger_synth.commands.outputs import fail, int_at_least, prepare_outputs

HELP = "write the RViz config for one body's hands (RobotModel TF Prefix body_<id>)"
ROBOT_MODEL_CLASS = 'rviz_default_plugins/RobotModel'
COMMAND = 'rviz-config'


def hand_tf_prefix(body_id: int) -> str:
    """Return the RobotModel TF Prefix of a body's hands (robot_state_publisher's prefix)."""
    return f'body_{int(body_id)}'


def rviz_config_for_body(template: str, body_id: int) -> str:
    """
    Return the RViz config ``template`` (YAML text) with every RobotModel following a body.

    Raises ValueError when the template is not YAML, not an RViz config, or holds no RobotModel
    display.
    """
    import yaml

    try:
        document = yaml.safe_load(template)
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        where = f'line {mark.line + 1}: ' if mark is not None else ''
        raise ValueError(f'not YAML: {where}{getattr(error, "problem", None) or error}') from None
    manager = document.get('Visualization Manager') if isinstance(document, dict) else None
    if not isinstance(manager, dict):
        raise ValueError("not an RViz config: no 'Visualization Manager' mapping")
    displays = manager.get('Displays') or []
    if not isinstance(displays, list):
        raise ValueError("not an RViz config: 'Displays' is not a list")
    models = [d for d in displays if isinstance(d, dict) and d.get('Class') == ROBOT_MODEL_CLASS]
    if not models:
        raise ValueError(f'no {ROBOT_MODEL_CLASS} display in the RViz config')
    for model in models:
        model['TF Prefix'] = hand_tf_prefix(body_id)
    return yaml.safe_dump(document, sort_keys=False, default_flow_style=False)


def default_template() -> Path:
    """Return the package's RViz config: installed share folder, else the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory('finger_synth'))
    except (ImportError, LookupError, OSError):  # no ament index: a source checkout
        share = Path(__file__).resolve().parents[2]
    return share / 'rviz' / 'finger_synth.rviz'


def add_arguments(parser):
    """Add the rviz_config command's options to ``parser``."""
    parser.add_argument('--body-id', type=int_at_least(0), default=1,
                        help='body whose hands RViz shows (>= 0)')
    parser.add_argument('--template', type=Path, default=None, metavar='FILE',
                        help="RViz config to start from (default: the package's)")
    parser.add_argument('--out', type=Path, default=None,
                        help='file to write (default: finger_synth_body_<id>_<uid>.rviz in '
                             'the temporary directory)')


def run(args):
    """
    Write the config, print its path (nothing else on stdout); return 0, or 2 on bad input.

    The path ends with a newline only on a terminal: launch's ``$(command ...)`` does not
    strip its output, and ``rviz2 -d`` would be handed a path ending in a newline.
    """
    template = args.template or default_template()
    out = args.out or Path(tempfile.gettempdir()) / (
        f'finger_synth_body_{args.body_id}_{os.getuid()}.rviz')
    named = f'--template {template}' if args.template else str(template)
    try:
        text = template.read_text()
    except FileNotFoundError:
        return fail(COMMAND, f'{named}: not found')
    except UnicodeDecodeError as error:
        return fail(COMMAND, f'{named}: not a text file ({error.reason} at byte {error.start})')
    except OSError as error:
        return fail(COMMAND, f'{named}: cannot read: {error.strerror or error}')
    try:
        text = rviz_config_for_body(text, args.body_id)
    except ValueError as error:
        return fail(COMMAND, f'{named}: {error}')
    try:
        prepare_outputs(files=(out,))
        out.write_text(text)
    except ValueError as error:  # a file in the way of its folder
        return fail(COMMAND, error)
    except OSError as error:
        return fail(COMMAND, f'{out}: cannot write: {error.strerror or error}')
    sys.stdout.write(str(out) + ('\n' if sys.stdout.isatty() else ''))
    return 0
