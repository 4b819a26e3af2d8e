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
A node's own command line: ``--help``, the parameter table it prints, and ROS arguments.

rcl parses ``--ros-args``; what it cannot parse reaches the user as one line without rcl's C
source locations, not as a traceback.
"""

import re

import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation

# What rclpy raises for --ros-args it cannot parse: rcl's own parse errors, and a ROS argument
# it does not know (``--ros-args --bogus``), which is a RuntimeError of its own in every distro.
RCLError = (rclpy_implementation.RCLError, rclpy_implementation.UnknownROSArgsError)


def help_requested(args) -> bool:
    """Return True when ``-h`` or ``--help`` comes before any ``--ros-args`` in ``args``."""
    own = list(args[1:])
    if '--ros-args' in own:
        own = own[:own.index('--ros-args')]
    return '-h' in own or '--help' in own


def own_arguments(argv: list) -> list:
    """
    Return ``argv`` without its ROS arguments (rclpy's ``remove_ros_args``).

    Where rcl cannot parse them, the arguments before ``--ros-args``: :func:`run_node`'s
    ``rclpy.init`` then says what is wrong with them.
    """
    try:
        return rclpy.utilities.remove_ros_args(argv)
    except RCLError:
        return list(argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv)


def ros_args_error(error: Exception) -> str:
    """Return rcl's complaint about the command line without its C source locations."""
    if isinstance(error, rclpy_implementation.UnknownROSArgsError):
        # Its text is the Python list of the arguments rcl did not know.
        unknown = ' '.join(re.findall(r"'((?:[^'\\]|\\.)*)'", str(error))) or str(error)
        text = f'unknown ROS argument(s) {unknown}'
    else:
        text = re.sub(r',? at /\S+:\d+', '', str(error))
        text = text.replace('failed to initialize rcl: ', '')
    return f'bad --ros-args: {text} (the forms are -p name:=value and --params-file FILE)'


def parameter_table(parameters: dict) -> str:
    """
    Return a node's ``{name: (default, description)}`` table as aligned text lines.

    One line per parameter: its name, default (Python literal) and description.
    """
    width = max(len(name) for name in parameters)
    # A string array is declared as [''] because rclpy cannot infer the type of an empty
    # list; the user sees the empty list it stands for.
    shown = {name: '[]' if default == [''] else repr(default)
             for name, (default, _) in parameters.items()}
    # A long default (a package:// path) overruns its column rather than widening every line.
    column = min(24, max(len(text) for text in shown.values()))
    return '\n'.join(f'  {name:<{width}}  {shown[name]:<{column}}  {description}'
                     for name, (_, description) in parameters.items())


def node_help(name: str, parameters: dict) -> str:
    """Return the ``--help`` text of node ``name`` (module ``finger_synth.nodes.<name>``)."""
    return (f'{name}\n\nusage: python -m finger_synth.nodes.{name} '
            f'--ros-args -p name:=value ...\n\nparameters (name, default, description):\n'
            f'{parameter_table(parameters)}\n')
