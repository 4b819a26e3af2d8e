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
The layers of DESIGN.md hold: who may import whom inside the package, and rclpy only in nodes.

The table is written out here (the suite reads no file outside the repository): a change to
the design is a change to this test.
"""

import ast
from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / 'finger_synth'
ROS_LAYER = {'nodes'}  # DESIGN.md: only the nodes import rclpy and messages in their source
# Layers that load ROS through the nodes they import at module level (the latency bench's
# probe), so not checked for it in sys.modules.
LOADS_NODES = ROS_LAYER | {'tools'}
ROS_ROOTS = ('rclpy', 'rosidl_runtime_py', 'tf2_ros', 'launch', 'launch_ros', 'rosgraph_msgs')
# DESIGN.md's layer table: layer -> the package-internal layers it may import (besides itself).
CORE_LAYERS = {
    'motion': set(),
    'sensor': {'motion'},
    'corpus': {'motion'},
    'learn': {'motion', 'sensor'},
    'evaluation': {'learn', 'sensor', 'motion', 'corpus'},
    'sources': {'sensor', 'motion'},
    'synthesis': {'learn', 'sensor', 'motion'},
    'bags': {'sensor', 'motion'},
}
ALLOWED = dict(CORE_LAYERS)
ALLOWED['nodes'] = set(CORE_LAYERS)
# DESIGN.md's 'tools, demo' row is one layer: each may import the other.
ALLOWED['tools'] = ALLOWED['demo'] = set(CORE_LAYERS) | {'nodes', 'tools', 'demo'}
ALLOWED['commands'] = set(CORE_LAYERS) | {'nodes', 'tools', 'demo'}
# The package's own top-level modules (cli, __main__) dispatch to the commands.
TOP = ''
ALLOWED[TOP] = set(ALLOWED['commands']) | {'commands'}


def _is_ros_module(name):
    root = name.split('.')[0]
    return root in ROS_ROOTS or root.endswith('_msgs') or root.endswith('_srvs')


def _core_modules(excluded=ROS_LAYER):
    for path in sorted(PACKAGE.rglob('*.py')):
        parts = path.relative_to(PACKAGE).parts
        if parts[0] in excluded:
            continue
        yield path


def _imported_names(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.lineno, node.module


def _layer_of(path):
    parts = path.relative_to(PACKAGE).parts
    return parts[0] if len(parts) > 1 else TOP


def _package_imports(path, source=None):
    """Yield (line, layer) for every import of a finger_synth module, relative ones resolved."""
    tree = ast.parse(path.read_text() if source is None else source, filename=str(path))
    package = ['finger_synth'] + list(path.relative_to(PACKAGE).parts[:-1])
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            module = '.'.join(base + ([node.module] if node.module else []))
            # ``from finger_synth import corpus`` names the layer in the imported names.
            names = ([f'{module}.{alias.name}' for alias in node.names]
                     if module == 'finger_synth' else [module])
        else:
            continue
        for name in names:
            parts = name.split('.')
            if parts[0] == 'finger_synth' and len(parts) > 1:
                layer = parts[1] if parts[1] in ALLOWED else TOP
                yield node.lineno, layer


def _layer_violations(path, source=None):
    layer = _layer_of(path)
    allowed = ALLOWED[layer] | {layer}
    return [f'{path.relative_to(REPO)}:{line}: {layer or "finger_synth"} imports '
            f'{imported or "finger_synth"}'
            for line, imported in _package_imports(path, source) if imported not in allowed]


def test_every_folder_of_the_package_is_a_layer_of_the_table():
    folders = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / '__init__.py').exists()}
    assert folders <= set(ALLOWED), sorted(folders - set(ALLOWED))


def test_the_layer_check_flags_an_import_against_the_table():
    sources = PACKAGE / 'sources' / 'simulated.py'
    assert _layer_violations(sources, 'from finger_synth.corpus.generator import corpus_take\n')
    assert _layer_violations(sources, 'from ..learn import features\n')
    assert _layer_violations(sources, 'import finger_synth.nodes.kinect_bridge\n')
    assert _layer_violations(PACKAGE / 'motion' / 'bvh.py', 'from finger_synth import sensor\n')
    assert not _layer_violations(sources, 'from finger_synth.motion.take import MocapTake\n'
                                          'from . import base\n')
    assert not _layer_violations(PACKAGE / 'cli.py', 'from finger_synth.commands import train\n')


def test_each_layer_imports_only_the_layers_below_it():
    offenders = [v for path in sorted(PACKAGE.rglob('*.py')) for v in _layer_violations(path)]
    assert not offenders, '\n'.join(offenders)


def test_the_scanner_recognises_ros_imports():
    assert _is_ros_module('rclpy.node')
    assert _is_ros_module('sensor_msgs.msg')
    assert not _is_ros_module('numpy')
    assert not _is_ros_module('finger_synth.motion.bvh')


def test_no_core_module_imports_ros_in_its_source():
    offenders = [f'{path.relative_to(REPO)}:{line}: imports {name}'
                 for path in _core_modules() for line, name in _imported_names(path)
                 if _is_ros_module(name)]
    assert not offenders, '\n'.join(offenders)


def _module_name(path):
    parts = list(path.relative_to(REPO).with_suffix('').parts)
    if parts[-1] == '__init__':
        parts = parts[:-1]
    return '.'.join(parts)


@pytest.mark.slow
def test_importing_the_whole_core_loads_no_ros_module():
    # The source scan misses imports done by third-party code on our behalf: check sys.modules.
    names = [_module_name(path) for path in _core_modules(LOADS_NODES)
             if path.name != '__main__.py']
    script = (
        'import importlib, sys\n'
        f'for name in {names!r}:\n'
        '    importlib.import_module(name)\n'
        'bad = sorted(m for m in sys.modules if m.split(".")[0] == "rclpy"\n'
        '             or m.split(".")[0].endswith("_msgs"))\n'
        'print("\\n".join(bad))\n')
    result = subprocess.run([sys.executable, '-c', script], cwd=REPO, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == '', 'core imports pulled in: ' + result.stdout
