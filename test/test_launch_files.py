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
Every launch file against the package: executables, files, parameters, topics and arguments.

``launch`` cannot be installed here, so each XML launch file is parsed and every name in it is
held against what the package really provides: console scripts in setup.py, files installed by
its data_files, package dependencies in package.xml, the parameter tables the nodes declare
(``PARAMETERS`` in each node module) and the topics the nodes and the RViz config use. The
substitutions ``$(var)``, ``$(find-pkg-share)`` and ``$(command 'cat ...')`` are evaluated
with the argument defaults, and the bridge is started with the resulting parameters.
"""

import ast
from pathlib import Path
import re
import xml.etree.ElementTree as ElementTree

from finger_synth.nodes import finger_synth_node, kinect_bridge
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
LAUNCH_FILES = sorted((REPO / 'launch').glob('*.launch.xml'))
PACKAGE = 'finger_synth'
NODE_PARAMETERS = {'kinect_bridge': kinect_bridge.PARAMETERS,
                   'finger_synth_node': finger_synth_node.PARAMETERS}
# Parameters of nodes from other packages that the launch files may set.
FOREIGN_PARAMETERS = {'robot_state_publisher': {'robot_description', 'frame_prefix',
                                                'publish_frequency', 'ignore_timestamp'},
                      'rviz2': set()}
TAG_ATTRIBUTES = {
    'launch': set(), 'arg': {'name', 'default', 'description', 'value'},
    'node': {'pkg', 'exec', 'name', 'namespace', 'output', 'args', 'if', 'unless'},
    'param': {'name', 'value', 'from'}, 'remap': {'from', 'to'},
    'include': {'file', 'if', 'unless'}, 'executable': {'cmd', 'output', 'if', 'unless'},
    'group': {'if', 'unless', 'scoped'},
}


def console_scripts():
    tree = ast.parse((REPO / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    return {ast.literal_eval(item).split('=')[0].strip()
                            for item in value.elts}
    raise AssertionError('setup.py has no console_scripts')


def exec_depends():
    root = ElementTree.parse(REPO / 'package.xml').getroot()
    return {e.text for e in root.iter('exec_depend')}


def installed_files():
    """Files setup.py installs into share/finger_synth, as repo-relative paths."""
    text = (REPO / 'setup.py').read_text()
    files = set()
    for pattern in re.findall(r"glob\('([^']+)'\)", text):
        files |= {str(p.relative_to(REPO)) for p in REPO.glob(pattern)}
    return files


def _split_substitution(text, start):
    """Return (inner text, end index) of the ``$(...)`` starting at ``start``."""
    depth, i, quote = 0, start + 2, None
    while i < len(text):
        c = text[i]
        if quote:
            quote = None if c == quote else quote
        elif c in '\'"':
            quote = c
        elif text.startswith('$(', i):
            depth += 1
            i += 1
        elif c == ')':
            if depth == 0:
                return text[start + 2:i], i + 1
            depth -= 1
        i += 1
    raise AssertionError(f'unbalanced substitution in {text!r}')


class Evaluator:
    """Evaluate launch substitutions with argument values; record what was used."""

    def __init__(self, args):
        self.args = dict(args)
        self.used = set()

    def __call__(self, text):
        out, i = '', 0
        while True:
            j = text.find('$(', i)
            if j < 0:
                return out + text[i:]
            inner, end = _split_substitution(text, j)
            out += text[i:j] + self.substitute(inner)
            i = end

    def substitute(self, inner):
        kind, _, rest = inner.partition(' ')
        rest = self(rest.strip())
        if kind == 'var':
            assert rest in self.args, f'$(var {rest}) is not a declared argument'
            self.used.add(rest)
            value = self.args[rest]
            assert value is not None, f'required argument {rest} was not given'
            return value
        if kind == 'find-pkg-share':
            assert rest == PACKAGE or rest in exec_depends(), f'unknown package {rest}'
            return str(REPO) if rest == PACKAGE else f'/opt/ros/share/{rest}'
        if kind == 'command':
            command = rest.strip('\'"').split()
            assert command[0] == 'cat' and len(command) == 2, f'unexpected command {rest}'
            return Path(command[1]).read_text()
        raise AssertionError(f'unsupported substitution $({kind} ...)')


def declared_args(root):
    """Return {name: default or None} of a launch file's own arguments."""
    return {a.get('name'): a.get('default') for a in root.findall('arg')}


def evaluate(path, given=None):
    """Return (root, Evaluator, nodes) of one launch file with ``given`` argument values."""
    root = ElementTree.parse(path).getroot()
    args = declared_args(root)
    for name, value in (given or {}).items():
        assert name in args, f'{path.name}: argument {name} is not declared'
        args[name] = value
    return root, Evaluator(args)


def required_values(root):
    return {a.get('name'): f'/tmp/{a.get("name")}' for a in root.findall('arg')
            if a.get('default') is None}


def node_parameters(node, evaluate_text):
    """Merge a node's parameter files and params (in order) into one dict."""
    values = {}
    for param in node.findall('param'):
        if param.get('from'):
            path = Path(evaluate_text(param.get('from')))
            assert path.is_file(), f'parameter file {path} does not exist'
            assert str(path.relative_to(REPO)) in installed_files()
            document = yaml.safe_load(path.read_text())
            assert list(document) == [node.get('name')], \
                f'{path.name} is for {list(document)}, not node {node.get("name")}'
            values.update(document[node.get('name')]['ros__parameters'])
        else:
            values[param.get('name')] = yaml.safe_load(evaluate_text(param.get('value')))
    return values


@pytest.fixture(params=LAUNCH_FILES, ids=lambda p: p.name)
def launch_file(request):
    return request.param


def test_the_issue_s_launch_files_exist():
    names = {p.name for p in LAUNCH_FILES}
    assert {'live.launch.xml', 'simulated.launch.xml', 'bag_replay.launch.xml'} <= names
    assert all(name in installed_files() for name in
               (f'launch/{n}' for n in names))


def test_only_known_tags_and_attributes(launch_file):
    root = ElementTree.parse(launch_file).getroot()
    assert root.tag == 'launch'
    for element in root.iter():
        assert element.tag in TAG_ATTRIBUTES, f'{launch_file.name}: unknown tag {element.tag}'
        unknown = set(element.attrib) - TAG_ATTRIBUTES[element.tag]
        assert not unknown, f'{launch_file.name}: <{element.tag}> attributes {unknown}'
    for arg in root.findall('arg'):
        assert arg.get('description'), f'{launch_file.name}: arg {arg.get("name")} undocumented'
        assert 'value' not in arg.attrib
    for include in root.iter('include'):
        for arg in include.findall('arg'):
            assert set(arg.attrib) == {'name', 'value'}


def test_executables_packages_and_parameters_exist(launch_file):
    root, evaluate_text = evaluate(launch_file, required_values(
        ElementTree.parse(launch_file).getroot()))
    scripts = console_scripts()
    depends = exec_depends()
    for node in root.iter('node'):
        pkg, exe, name = node.get('pkg'), node.get('exec'), node.get('name')
        assert name, f'{launch_file.name}: node {exe} without a name'
        values = node_parameters(node, evaluate_text)
        evaluate_text(node.get('args', ''))
        for condition in ('if', 'unless'):
            if node.get(condition):
                assert evaluate_text(node.get(condition)) in ('true', 'false')
        if pkg == PACKAGE:
            assert exe in scripts, f'{launch_file.name}: {exe} is not a console script'
            table = NODE_PARAMETERS[exe]
            for key, value in values.items():
                if key == 'use_sim_time':
                    assert isinstance(value, bool)
                    continue
                assert key in table, f'{launch_file.name}: {exe} declares no parameter {key}'
                default = table[key][0]
                if isinstance(default, (bool, int, float, str, list)):
                    assert type(value) is type(default), \
                        f'{launch_file.name}: {exe}.{key} = {value!r}, expected a ' \
                        f'{type(default).__name__}'
        else:
            assert pkg in depends, f'{launch_file.name}: {pkg} is not an exec_depend'
            unknown = set(values) - FOREIGN_PARAMETERS[pkg] - {'use_sim_time'}
            assert not unknown, f'{launch_file.name}: {pkg} has no parameters {unknown}'


def test_arguments_are_all_used_and_includes_pass_declared_ones(launch_file):
    root = ElementTree.parse(launch_file).getroot()
    given = required_values(root)
    _, evaluate_text = evaluate(launch_file, given)
    for element in root.iter():
        for key, value in element.attrib.items():
            if element.tag != 'arg' or key in ('default', 'value'):
                evaluate_text(value)
    assert evaluate_text.used == set(declared_args(root)), \
        f'{launch_file.name}: unused arguments {set(declared_args(root)) - evaluate_text.used}'
    for include in root.iter('include'):
        path = Path(evaluate_text(include.get('file')))
        assert path.is_file() and str(path.relative_to(REPO)) in installed_files()
        included = ElementTree.parse(path).getroot()
        inner = declared_args(included)
        passed = {a.get('name'): evaluate_text(a.get('value')) for a in include.findall('arg')}
        assert set(passed) <= set(inner), \
            f'{path.name} does not declare {set(passed) - set(inner)}'
        missing = {n for n, d in inner.items() if d is None} - set(passed)
        assert not missing, f'{launch_file.name} leaves {path.name} arguments {missing} unset'
        evaluate(path, passed)  # the included file evaluates with what it is given


def test_topics_and_frames_agree_with_the_nodes_and_the_rviz_config():
    root, evaluate_text = evaluate(REPO / 'launch' / 'hands_display.launch.xml')
    rsp = next(n for n in root.iter('node') if n.get('pkg') == 'robot_state_publisher')
    remaps = {r.get('from'): evaluate_text(r.get('to')) for r in rsp.findall('remap')}
    output = finger_synth_node.PARAMETERS['output_topic'][0]
    assert remaps['joint_states'] == f'{output}/body_1'  # per_body_topics output of body 1
    values = node_parameters(rsp, evaluate_text)
    assert values['frame_prefix'] == 'body_1/'  # what the bridge attaches to the wrists
    assert '<robot name="finger_synth_hands">' in values['robot_description']
    rviz = yaml.safe_load((REPO / 'rviz' / 'finger_synth.rviz').read_text())
    displays = {d['Class']: d for d in rviz['Visualization Manager']['Displays']}
    model = displays['rviz_default_plugins/RobotModel']
    assert model['Description Topic']['Value'] == remaps['robot_description']
    markers = displays['rviz_default_plugins/MarkerArray']['Topic']['Value']
    assert markers == '/' + kinect_bridge.PARAMETERS['marker_topic'][0]
    assert rviz['Visualization Manager']['Global Options']['Fixed Frame'] == \
        kinect_bridge.PARAMETERS['mount_parent_frame'][0]
    rviz_node = next(n for n in root.iter('node') if n.get('pkg') == 'rviz2')
    config = Path(evaluate_text(rviz_node.get('args')).split()[-1])
    assert config.is_file() and str(config.relative_to(REPO)) in installed_files()


def test_synthesis_nodes_publish_per_body_topics_for_robot_state_publisher(launch_file):
    root, evaluate_text = evaluate(launch_file, required_values(
        ElementTree.parse(launch_file).getroot()))
    for node in root.iter('node'):
        if node.get('exec') == 'finger_synth_node':
            assert node_parameters(node, evaluate_text)['per_body_topics'] is True


def test_bag_replay_plays_with_clock_and_every_node_uses_sim_time():
    path = REPO / 'launch' / 'bag_replay.launch.xml'
    root, evaluate_text = evaluate(path, required_values(ElementTree.parse(path).getroot()))
    (player,) = root.iter('executable')
    command = evaluate_text(player.get('cmd')).split()
    assert command[:3] == ['ros2', 'bag', 'play'] and '--clock' in command
    for node in root.iter('node'):
        assert node_parameters(node, evaluate_text)['use_sim_time'] is True
    (include,) = root.iter('include')
    passed = {a.get('name'): evaluate_text(a.get('value')) for a in include.findall('arg')}
    inner_root, inner = evaluate(Path(evaluate_text(include.get('file'))), passed)
    for node in inner_root.iter('node'):
        assert node_parameters(node, inner)['use_sim_time'] is True
    for name in ('live.launch.xml', 'simulated.launch.xml'):
        live = REPO / 'launch' / name
        root, evaluate_text = evaluate(live, required_values(ElementTree.parse(live).getroot()))
        for node in root.iter('node'):
            assert node_parameters(node, evaluate_text)['use_sim_time'] is False


@pytest.mark.ros
@pytest.mark.parametrize('name', ['simulated.launch.xml', 'live.launch.xml'])
def test_the_bridge_starts_with_the_parameters_a_launch_file_gives_it(name):
    import socket

    import rclpy
    from rclpy.parameter import Parameter

    path = REPO / 'launch' / name
    root, evaluate_text = evaluate(path, required_values(ElementTree.parse(path).getroot()))
    node = next(n for n in root.iter('node') if n.get('exec') == 'kinect_bridge')
    values = node_parameters(node, evaluate_text)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        overrides = [Parameter(k, value=v) for k, v in values.items()]
        if values['source'] == 'json_stream':
            # Port 0 means the source's default port; pick one that is surely free.
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
                probe.bind(('127.0.0.1', 0))
                free = probe.getsockname()[1]
            overrides = [o for o in overrides if o.name != 'port'] + [Parameter('port',
                                                                                value=free)]
        bridge = kinect_bridge.KinectBridge(context=context, parameter_overrides=overrides)
        try:
            assert bridge.values['source'] == values['source']
            assert bridge.values['hand_body_ids'] == [1]
        finally:
            bridge.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_bridge_parameter_file_holds_every_declared_parameter_at_its_default():
    document = yaml.safe_load((REPO / 'config' / 'kinect_bridge.yaml').read_text())
    values = document['kinect_bridge']['ros__parameters']
    assert list(values) == list(kinect_bridge.PARAMETERS)
    for name, (default, _) in kinect_bridge.PARAMETERS.items():
        assert values[name] == default and type(values[name]) is type(default), name
