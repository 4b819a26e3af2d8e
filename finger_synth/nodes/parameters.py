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
Declare a node's ROS parameters from its module-level ``PARAMETERS`` table.

Every node module holds ``PARAMETERS = {name: (default, description)}`` (the launch-file tests
and the config files are checked against it); :func:`declare_parameters` turns such a table
into declared parameters and returns their values, each checked against its default's type;
:func:`resolve_package_uri` turns a ``package://`` parameter value into a path.
"""

import difflib
from pathlib import Path

from finger_synth.nodes.runtime import StartupError
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter


def _typed(name: str, default, value):
    # Declared with dynamic typing so that an integer given for a float (hold_time:=1) is
    # taken as the float it means; anything else of the wrong type is a start-up error.
    def convert(want, got):
        if isinstance(want, bool) or isinstance(got, bool):
            ok = isinstance(want, bool) and isinstance(got, bool)
        elif isinstance(want, float):
            ok = isinstance(got, (int, float))
            got = float(got) if ok else got
        else:
            ok = isinstance(got, type(want))
        if not ok:
            raise StartupError(f'parameter {name}: expected {type(want).__name__}'
                               f'{" list" if isinstance(default, list) else ""} like '
                               f'{default!r}, got {value!r}')
        return got
    if isinstance(default, list):
        if not isinstance(value, (list, tuple)):
            raise StartupError(f'parameter {name}: expected a list like {default!r}, got '
                               f'{value!r}')
        return [convert(default[0], v) for v in value] if default else list(value)
    return convert(default, value)


def _override(node, name: str):
    # rclpy keeps a node's command-line and parameter-file overrides in this dict (Humble on).
    parameter = getattr(node, '_parameter_overrides', {}).get(name)
    return None if parameter is None else parameter.value


def _names_of_every_node() -> frozenset:
    # Imported here: the node modules import this one.
    from finger_synth.nodes.joint_state_recorder import PARAMETERS as recorder
    from finger_synth.nodes.replay import PARAMETERS as replay
    from finger_synth.sources.bridge import PARAMETERS as bridge
    from finger_synth.synthesis.parameters import PARAMETERS as synthesis
    return frozenset().union(recorder, replay, bridge, synthesis)


def _warn_unknown(node, table: dict) -> None:
    """Warn of overrides no parameter of ``table`` (nor rclpy's own) takes: a typo, likely."""
    # A parameter file's '/**' section reaches every node; rclpy does not say where an
    # override came from, so a name another node of this package takes is not warned of.
    shared = _names_of_every_node()
    for name in sorted(getattr(node, '_parameter_overrides', {})):
        # rclpy's own (use_sim_time) are declared by now; qos_overrides.* only where used.
        if node.has_parameter(name) or name.startswith('qos_overrides.') or name in shared:
            continue
        close = difflib.get_close_matches(name, table, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ''
        node.get_logger().warning(f"parameter '{name}' is not one of this node's: "
                                  f'ignored{hint}')


def declare_parameters(node, table: dict, read_only: bool = True) -> dict:
    """
    Declare every parameter of ``table`` on ``node``; return ``{name: value}``.

    Parameters
    ----------
    node
        the rclpy Node (overrides from the command line or parameter files apply).
    table
        ``{name: (default, description)}``. An empty-list default is declared as an integer
        array without a value (rclpy cannot type an empty list; ROS parameter files give
        ``[]`` no type either) and reads back as ``[]`` when it stays unset.
    read_only
        declare the parameters read-only (the nodes read them once, at start-up).

    Returns
    -------
    ``{name: value}``, each value of its default's type (an integer given for a float
    parameter reads back as that float).

    Raises
    ------
    finger_synth.nodes.runtime.StartupError
        an override of the wrong type (naming the parameter, the expected type and the
        value), or a name declared twice.

    """
    for name, (default, description) in table.items():
        typed_empty = default == []
        try:
            node.declare_parameter(
                name, Parameter.Type.INTEGER_ARRAY if typed_empty else default,
                ParameterDescriptor(description=description, read_only=read_only,
                                    dynamic_typing=not typed_empty))
        except ParameterException as error:
            if typed_empty:
                raise StartupError(f'parameter {name}: expected a list of integers such as '
                                   f'[1, 2] ([] for none), got {_override(node, name)!r}'
                                   ) from None
            raise StartupError(f'parameter {name}: {error}') from None
    _warn_unknown(node, table)
    values = {}
    for name, (default, _) in table.items():
        # get_parameter raises on a typed parameter without a value; get_parameter_or does not.
        parameter = node.get_parameter_or(name)
        if parameter.type_ == Parameter.Type.NOT_SET:
            values[name] = []
        else:
            values[name] = _typed(name, default, parameter.value)
    return values


def resolve_package_uri(uri: str) -> str:
    """
    Turn ``package://finger_synth/<path>`` into a file path; other strings pass unchanged.

    The installed share folder is used when the ament index knows the package, else the
    source tree this module runs from (a checkout without ``colcon build``).
    """
    prefix = 'package://'
    if not uri.startswith(prefix):
        return uri
    package, _, relative = uri[len(prefix):].partition('/')
    try:
        from ament_index_python.packages import get_package_share_directory
        candidate = Path(get_package_share_directory(package)) / relative
        if candidate.exists():
            return str(candidate)
    except (ImportError, LookupError, OSError, ValueError):
        pass
    source = Path(__file__).resolve().parents[2]
    if package == 'finger_synth' and (source / relative).exists():
        return str(source / relative)
    raise ValueError(f'{uri}: package {package!r} not found (neither installed nor a '
                     'source checkout)')
