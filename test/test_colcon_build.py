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

"""A real ``colcon build`` of the package: the install space holds console scripts and data."""

import ast
import os
from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]
COLCON = Path(sys.executable).with_name('colcon')


def _declared_console_scripts():
    tree = ast.parse((REPO / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    return [ast.literal_eval(item).split('=')[0].strip() for item in value.elts]
    raise AssertionError('setup.py declares no console_scripts')


@pytest.fixture(scope='module')
def install_space(tmp_path_factory):
    base = tmp_path_factory.mktemp('colcon')
    result = subprocess.run(
        [str(COLCON), '--log-base', str(base / 'log'), 'build', '--base-paths', str(REPO),
         '--build-base', str(base / 'build'), '--install-base', str(base / 'install'),
         '--event-handlers', 'console_direct-'],
        cwd=base, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'Finished <<< finger_synth' in result.stdout, result.stdout
    return base / 'install' / 'finger_synth'


@pytest.mark.slow
def test_install_space_holds_every_console_script(install_space):
    scripts = _declared_console_scripts()
    assert {'kinect_bridge', 'finger_synth_node', 'replay'} <= set(scripts)
    installed = {path.name for path in (install_space / 'lib' / 'finger_synth').iterdir()}
    assert set(scripts) <= installed, sorted(set(scripts) - installed)


@pytest.mark.slow
def test_install_space_holds_every_data_file(install_space):
    share = install_space / 'share' / 'finger_synth'
    assert (share / 'package.xml').read_text() == (REPO / 'package.xml').read_text()
    index = install_space / 'share' / 'ament_index' / 'resource_index' / 'packages'
    assert (index / 'finger_synth').exists()
    for folder in ('launch', 'config', 'urdf', 'rviz'):
        wanted = sorted(p.name for p in (REPO / folder).iterdir() if p.is_file())
        assert wanted, f'{folder}/ is empty in the repository'
        assert sorted(p.name for p in (share / folder).iterdir()) == wanted, folder


@pytest.mark.slow
def test_installed_console_script_runs(install_space):
    site = next((install_space / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ, PYTHONPATH=str(site) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    script = install_space / 'lib' / 'finger_synth' / 'finger_synth_corpus'
    result = subprocess.run([sys.executable, str(script), '--help'], capture_output=True,
                            text=True, env=env, cwd=install_space, timeout=60)
    assert result.returncode == 0, result.stderr
    assert '--out' in result.stdout
    # The install space, not the source tree, served the import.
    where = 'import finger_synth; print(finger_synth.__file__)'
    probe = subprocess.run([sys.executable, '-c', where],
                           capture_output=True, text=True, env=env, cwd=install_space, timeout=60)
    assert str(install_space) in probe.stdout, probe.stdout + probe.stderr
