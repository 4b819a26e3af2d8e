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
into declared parameters and returns their values.
"""

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.parameter import Parameter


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

    Raises
    ------
    rclpy.exceptions.ParameterException
        an override of the wrong type, or a name declared twice.

    """
    for name, (default, description) in table.items():
        if default == []:
            default = Parameter.Type.INTEGER_ARRAY
        node.declare_parameter(name, default, ParameterDescriptor(
            description=description, read_only=read_only))
    values = {}
    for name in table:
        # get_parameter raises on a typed parameter without a value; get_parameter_or does not.
        parameter = node.get_parameter_or(name)
        values[name] = [] if parameter.type_ == Parameter.Type.NOT_SET else parameter.value
    return values
