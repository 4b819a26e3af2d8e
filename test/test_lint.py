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

"""The ament linters a real ROS install runs on this package, plus the license header check."""

from pathlib import Path

from ament_flake8.main import main_with_errors as flake8_main
from ament_pep257.main import main as pep257_main
import pytest

REPO = Path(__file__).resolve().parents[1]
HEADER = (REPO / 'scripts' / 'license_header.txt').read_text().splitlines()
# What ament_flake8/pep257 would scan in a ROS workspace: the package's own Python.
LINT_PATHS = [str(REPO / name)
              for name in ('finger_synth', 'test', 'setup.py', 'launch', 'examples')
              if (REPO / name).exists()]


def _python_files():
    files = []
    for path in LINT_PATHS:
        path = Path(path)
        files.extend([path] if path.is_file() else sorted(path.rglob('*.py')))
    return files


@pytest.mark.linter
def test_flake8():
    rc, errors = flake8_main(argv=['--linelength', '99'] + LINT_PATHS)
    assert rc == 0, 'Found %d code style errors / warnings:\n' % len(errors) + '\n'.join(errors)


@pytest.mark.linter
def test_pep257():
    rc = pep257_main(argv=LINT_PATHS)
    assert rc == 0, 'Found docstring style errors'


@pytest.mark.linter
def test_every_source_file_carries_the_license_header():
    shell = sorted((REPO / 'scripts').glob('*.sh')) + [REPO / '.ci' / 'run']
    missing = []
    for path in _python_files() + shell:
        lines = path.read_text().splitlines()
        if lines and lines[0].startswith('#!'):
            lines = lines[1:]
        if lines[:len(HEADER)] != HEADER:
            missing.append(str(path.relative_to(REPO)))
    assert not missing, 'license header missing or altered in: ' + ', '.join(missing)
