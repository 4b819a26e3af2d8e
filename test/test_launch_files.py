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
substitutions ``$(var)``, ``$(find-pkg-share)``, ``$(find-pkg-prefix)``, ``$(eval)`` (string
comparisons) and ``$(command ...)`` (``cat`` and ``finger_synth_rviz_config``) are evaluated
with the argument defaults, and the bridge is started with the resulting parameters. The real
launch library runs them by hand (README, "Checking the launch files here").
"""

import argparse
import ast
import os
from pathlib import Path
import pty
import re
import subprocess
import sys
import xml.etree.ElementTree as ElementTree

from finger_synth import cli
from finger_synth.commands import rviz_config
from finger_synth.nodes import finger_synth_node, kinect_bridge, replay
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
LAUNCH_FILES = sorted((REPO / 'launch').glob('*.launch.xml'))
PACKAGE = 'finger_synth'
PREFIX = '/opt/ros/finger_synth'  # what $(find-pkg-prefix finger_synth) gives here
NODE_PARAMETERS = {'kinect_bridge': kinect_bridge.PARAMETERS,
                   'finger_synth_node': finger_synth_node.PARAMETERS,
                   'replay': replay.PARAMETERS}
# Parameters of nodes from other packages that the launch files may set.
FOREIGN_PARAMETERS = {'robot_state_publisher': {'robot_description', 'frame_prefix',
                                                'publish_frequency', 'ignore_timestamp'},
                      'rviz2': set()}
TAG_ATTRIBUTES = {
    'launch': set(), 'arg': {'name', 'default', 'description', 'value'},
    'node': {'pkg', 'exec', 'name', 'namespace', 'output', 'args', 'if', 'unless'},
    'param': {'name', 'value', 'from', 'type'}, 'remap': {'from', 'to'},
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
        self.rviz_configs = []  # the options of every finger_synth_rviz_config call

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
        if kind == 'find-pkg-prefix':
            assert rest == PACKAGE, f'unexpected package prefix {rest}'
            return PREFIX
        if kind == 'eval':
            # Only comparisons of quoted strings, as the launch files use them.
            match = re.fullmatch(r"'\"([^\"]*)\" == \"([^\"]*)\"'", rest)
            assert match, f'unsupported expression {rest}'
            return str(match.group(1) == match.group(2)).lower()
        if kind == 'command':
            command = rest.strip('\'"').split()
            if command[0] == f'{PREFIX}/lib/{PACKAGE}/finger_synth_rviz_config':
                assert command[0].rpartition('/')[2] in console_scripts()
                parser = argparse.ArgumentParser()
                rviz_config.add_arguments(parser)
                self.rviz_configs.append(parser.parse_args(command[1:]))
                return str(REPO / 'rviz' / 'finger_synth.rviz')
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
            # As launch_ros does: YAML unless type="str", and '' stays an empty string.
            text = evaluate_text(param.get('value'))
            values[param.get('name')] = text if param.get('type') == 'str' or not text \
                else yaml.safe_load(text)
    return values


def active(element, evaluate_text):
    """Return whether an element's if/unless conditions let it run."""
    if element.get('if') and evaluate_text(element.get('if')) != 'true':
        return False
    return not (element.get('unless') and evaluate_text(element.get('unless')) == 'true')


def included(root, evaluate_text):
    """Return (root, Evaluator) of every file ``root`` includes, with the arguments passed."""
    out = []
    for include in root.iter('include'):
        passed = {a.get('name'): evaluate_text(a.get('value')) for a in include.findall('arg')}
        out.append(evaluate(Path(evaluate_text(include.get('file'))), passed))
    return out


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
    # RViz looks the links up as <TF Prefix>/<link>: the prefix must be the body's.
    assert model['TF Prefix'] + '/' == values['frame_prefix']
    root, evaluate_text = evaluate(REPO / 'launch' / 'hands_display.launch.xml',
                                   {'body_id': '4'})
    rviz_node = next(n for n in root.iter('node') if n.get('pkg') == 'rviz2')
    evaluate_text(rviz_node.get('args'))
    (options,) = evaluate_text.rviz_configs
    assert options.body_id == 4 and options.template is None and options.out is None


def test_rviz_config_follows_the_body(tmp_path, capsys):
    template = (REPO / 'rviz' / 'finger_synth.rviz').read_text()
    document = yaml.safe_load(rviz_config.rviz_config_for_body(template, 7))
    models = [d for d in document['Visualization Manager']['Displays']
              if d['Class'] == rviz_config.ROBOT_MODEL_CLASS]
    assert [m['TF Prefix'] for m in models] == ['body_7']
    for model in models:
        model['TF Prefix'] = 'body_1'
    assert document == yaml.safe_load(template)  # nothing else changed
    out = tmp_path / 'hands.rviz'
    parser = argparse.ArgumentParser()
    rviz_config.add_arguments(parser)
    assert rviz_config.run(parser.parse_args(['--body-id', '3', '--out', str(out)])) == 0
    # Only the path on stdout, nothing on stderr: launch's $(command) fails on stderr output.
    assert capsys.readouterr() == (str(out), '')
    assert '    TF Prefix: body_3\n' in out.read_text()
    nested = tmp_path / 'new' / 'folder' / 'hands.rviz'  # its folder is made
    assert rviz_config.run(parser.parse_args(['--body-id', '3', '--out', str(nested)])) == 0
    assert capsys.readouterr().out == str(nested) and nested.read_text() == out.read_text()
    bad = tmp_path / 'bad.rviz'
    bad.write_text('Visualization Manager: {Displays: []}\n')
    assert rviz_config.run(parser.parse_args(['--template', str(bad), '--out',
                                              str(out)])) == 2
    assert capsys.readouterr().err == (f'rviz-config: error: --template {bad}: no '
                                       'rviz_default_plugins/RobotModel display in the RViz '
                                       'config\n')
    missing = tmp_path / 'missing.rviz'
    assert rviz_config.run(parser.parse_args(['--template', str(missing), '--out',
                                              str(out)])) == 2
    assert capsys.readouterr() == ('', f'rviz-config: error: --template {missing}: not found\n')
    for text, complaint in [('Displays: [a, : b\n', 'not YAML: line 1: '),
                            ('- just a list\n', "not an RViz config: no 'Visualization Manager'"),
                            ('Visualization Manager: {Displays: [1, x]}\n', 'no rviz_default'),
                            ('Visualization Manager: {Displays: 5}\n',
                             "not an RViz config: 'Displays' is not a list"),
                            (b'\x89PNG\r\n\x1a\n\xff\xfe', 'not a text file (')]:
        if isinstance(text, bytes):
            bad.write_bytes(text)
        else:
            bad.write_text(text)
        assert rviz_config.run(parser.parse_args(['--template', str(bad), '--out',
                                                  str(out)])) == 2
        assert capsys.readouterr().err.startswith(
            f'rviz-config: error: --template {bad}: {complaint}')


@pytest.mark.parametrize('body_id', ['-1', 'x'])
def test_rviz_config_refuses_a_body_id_below_0(tmp_path, capsys, body_id):
    out = tmp_path / 'hands.rviz'
    with pytest.raises(SystemExit) as exit_:
        cli.main(['rviz-config', '--body-id', body_id, '--out', str(out)])
    assert exit_.value.code == 2
    assert (f'rviz-config: error: argument --body-id: expected an integer >= 0, got '
            f'{body_id!r}') in capsys.readouterr().err
    assert not out.exists()


def test_synthesis_nodes_publish_per_body_topics_for_robot_state_publisher(launch_file):
    root, evaluate_text = evaluate(launch_file, required_values(
        ElementTree.parse(launch_file).getroot()))
    for node in root.iter('node'):
        if node.get('exec') == 'finger_synth_node':
            assert node_parameters(node, evaluate_text)['per_body_topics'] is True


@pytest.mark.parametrize('player', ['ros2', 'replay'])
def test_bag_replay_plays_with_clock_and_every_node_uses_sim_time(player):
    path = REPO / 'launch' / 'bag_replay.launch.xml'
    given = dict(required_values(ElementTree.parse(path).getroot()), player=player)
    root, evaluate_text = evaluate(path, given)
    players = [e for e in root if e.tag in ('executable', 'node')
               and active(e, evaluate_text) and e.get('exec') != 'finger_synth_node']
    (chosen,) = players  # exactly one player runs
    if player == 'ros2':
        command = evaluate_text(chosen.get('cmd')).split()
        assert command[:4] == ['ros2', 'bag', 'play', '/tmp/bag'] and '--clock' in command
        # --remap=RULE: as one word, argparse's nargs='+' cannot swallow a following argument.
        remaps = [word.split('=', 1)[1] for word in command if word.startswith('--remap=')]
    else:
        assert chosen.get('exec') == 'replay'
        values = node_parameters(chosen, evaluate_text)
        assert values == {'bag': '/tmp/bag', 'rate': 1.0}
        remaps = [f"{r.get('from')}:={r.get('to')}" for r in chosen.iter('remap')]
        assert replay.PARAMETERS['clock'][0] is True  # the replay node publishes /clock
    # A bag holding the node's recorded output (the demo's) must not mix it with the live one.
    output = finger_synth_node.PARAMETERS['output_topic'][0]
    assert remaps == [f'{output}:={output}_recorded'], remaps
    for node in root.iter('node'):
        if node.get('exec') != 'replay':
            assert node_parameters(node, evaluate_text)['use_sim_time'] is True
    ((inner_root, inner),) = included(root, evaluate_text)
    for node in inner_root.iter('node'):
        assert node_parameters(node, inner)['use_sim_time'] is True
    with pytest.raises(AssertionError, match='not declared'):
        evaluate(path, dict(given, player_name='x'))


@pytest.mark.parametrize('value', ['false', 'true'])
def test_use_sim_time_is_declared_only_where_every_node_honours_it(launch_file, value):
    root = ElementTree.parse(launch_file).getroot()
    assert 'use_sim_time' in declared_args(root)
    root, evaluate_text = evaluate(launch_file, dict(required_values(root),
                                                     use_sim_time=value))
    files = [(root, evaluate_text)] + included(root, evaluate_text)
    nodes = [(node, ev) for r, ev in files for node in r.iter('node')
             if node.get('exec') != 'replay']  # the player keeps the wall clock
    assert nodes
    for node, ev in nodes:
        assert node_parameters(node, ev)['use_sim_time'] is (value == 'true'), node.get('name')


def test_robot_description_is_passed_as_a_string_not_yaml():
    root, evaluate_text = evaluate(REPO / 'launch' / 'hands_display.launch.xml')
    rsp = next(n for n in root.iter('node') if n.get('pkg') == 'robot_state_publisher')
    (param,) = [p for p in rsp.findall('param') if p.get('name') == 'robot_description']
    assert param.get('type') == 'str'
    urdf = (REPO / 'urdf' / 'hands.urdf').read_text()
    assert node_parameters(rsp, evaluate_text)['robot_description'] == urdf


# Bridge parameters each source reads (kinect_bridge.py), beyond source itself.
SOURCE_SETTINGS = {'json_stream': {'host', 'port', 'protocol'}, 'osc': {'host', 'port'},
                   'azure_kinect': {'azure_topic', 'azure_frame'},
                   'file': {'file_path', 'loop', 'speed'}}


def test_live_launch_offers_every_source_and_its_settings():
    path = REPO / 'launch' / 'live.launch.xml'
    root = ElementTree.parse(path).getroot()
    description = next(a for a in root.findall('arg') if a.get('name') == 'source')
    assert set(re.findall(r'\w+', description.get('description'))) >= set(SOURCE_SETTINGS)
    bridge = next(n for n in root.iter('node') if n.get('exec') == 'kinect_bridge')
    from_args = {p.get('name'): p.get('value') for p in bridge.findall('param')
                 if p.get('value', '').startswith('$(var ')}
    for source, names in SOURCE_SETTINGS.items():
        for name in names:
            assert from_args.get(name) == f'$(var {name})', f'{source}: no {name}:= argument'
            default = declared_args(root)[name]
            assert default is not None, name
    _, evaluate_text = evaluate(path, {'model': '/tmp/m.npz', 'source': 'file',
                                       'file_path': '/data/s.jsonl', 'speed': '2.0'})
    values = node_parameters(bridge, evaluate_text)
    assert (values['source'], values['file_path'], values['speed']) == \
        ('file', '/data/s.jsonl', 2.0)
    assert type(values['loop']) is bool and values['azure_frame'] == 'depth_camera_link'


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


def test_the_readme_lists_every_argument_of_every_launch_file_and_no_other():
    rows = {}
    for line in (REPO / 'README.md').read_text().splitlines():
        match = re.match(r'\| `([a-z_]+\.launch\.xml)` \|.*\| (.*) \|$', line)
        if match:
            rows[match.group(1)] = set(re.findall(r'`([a-z_]+):=', match.group(2)))
    assert set(rows) == {p.name for p in LAUNCH_FILES}
    for path in LAUNCH_FILES:
        declared = set(declared_args(ElementTree.parse(path).getroot()))
        assert rows[path.name] == declared, path.name


def test_the_readme_says_what_hands_display_needs_from_the_nodes():
    # Included in a user's own launch file beside finger_synth_node at its defaults
    # (per_body_topics false), robot_state_publisher got no JointState and RViz found 5 of
    # the 55 hand links: the README's row named neither the topic nor the parameter.
    path = REPO / 'launch' / 'hands_display.launch.xml'
    remaps = {r.get('from'): r.get('to') for r in ElementTree.parse(path).getroot().iter('remap')}
    topic = remaps['joint_states'].replace('$(var body_id)', '<body_id>')
    row = next(line for line in (REPO / 'README.md').read_text().splitlines()
               if line.startswith(f'| `{path.name}` |'))
    for needed in (f'`{topic}`', '`per_body_topics:=true`', '`hand_body_ids`'):
        assert needed in row, needed


def _rviz_config_process(out, stdout):
    return subprocess.run([sys.executable, '-m', 'finger_synth', 'rviz-config', '--out', str(out)],
                          stdout=stdout, stderr=subprocess.PIPE, cwd=REPO, timeout=60)


def test_rviz_config_path_ends_in_a_newline_only_on_a_terminal(tmp_path):
    out = tmp_path / 'hands.rviz'
    piped = _rviz_config_process(out, subprocess.PIPE)
    # What launch's $(command ...) gets, unstripped, and hands to rviz2 -d.
    assert (piped.returncode, piped.stdout, piped.stderr) == (0, str(out).encode(), b'')
    leader, follower = pty.openpty()
    try:
        terminal = _rviz_config_process(out, follower)
        os.close(follower)
        follower = None
        assert terminal.returncode == 0, terminal.stderr
        assert os.read(leader, 4096).decode() == f'{out}\r\n'
    finally:
        os.close(leader)
        if follower is not None:
            os.close(follower)


def test_rviz_config_names_the_output_it_cannot_write(tmp_path):
    blocker = tmp_path / 'blocker'
    blocker.write_text('a file where the folder would go')
    result = _rviz_config_process(blocker / 'x.rviz', subprocess.PIPE)
    assert result.returncode == 2 and result.stdout == b''
    assert result.stderr.decode() == \
        f'rviz-config: error: {blocker}: exists and is not a folder\n'
