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

"""The commands' output paths and counts, checked before any work so a bad one costs nothing."""

import argparse
import json
import math
from pathlib import Path
import sys


def fail(command, message):
    """Print ``<command>: error: <message>`` on stderr; return 2, the usage-error status."""
    print(f'{command}: error: {message}', file=sys.stderr)
    return 2


def int_at_least(minimum):
    """
    Return an argparse ``type=`` that reads an integer >= ``minimum``.

    It raises argparse.ArgumentTypeError, so argparse names the option in its usage error
    (exit 2) before any work.
    """
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f'expected an integer >= {minimum}, got {text!r}')
        return value

    return parse


positive_int = int_at_least(1)


def finite_float(minimum, inclusive=True):
    """
    Return an argparse ``type=`` that reads a finite number >= ``minimum`` (> when not inclusive).

    As :func:`int_at_least`, a usage error naming the option: float() alone takes 'nan',
    'inf' and negative numbers, which then fail deep in the work or not at all.
    """
    bound = f'{">=" if inclusive else ">"} {minimum:g}'

    def parse(text):
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or value < minimum or (value == minimum and not inclusive):
            raise argparse.ArgumentTypeError(f'expected a finite number {bound}, got {text!r}')
        return value

    return parse


def skeleton_spec(text):
    """
    Return ``text``, an argparse ``type=`` for ``--skeleton``: a preset name or an existing file.

    Anything else is a usage error naming the option before any take is loaded (the mapping
    module, with numpy, is imported only when the option is given).
    """
    from finger_synth.motion.mapping import mapping_argument
    return mapping_argument(text)


def _make_folder(folder):
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ValueError(f'{folder}: exists and is not a folder') from None
    except OSError as error:
        raise ValueError(f'{folder}: cannot create the folder: {error.strerror or error}') \
            from None


def prepare_outputs(files=(), folders=()):
    """
    Create the parent folder of each output file and each output folder (with parents).

    Parameters
    ----------
    files : iterable of str or Path or None
        Files a command will write (None entries, options not given, are skipped).
    folders : iterable of str or Path or None
        Folders a command will write into.

    Raises
    ------
    ValueError
        Naming the path once: an output file that is a folder, or a folder that cannot be
        created (a file is in the way, no permission).

    """
    for path in (Path(p) for p in files if p is not None):
        if path.is_dir():
            raise ValueError(f'{path}: is a folder, expected a file name')
        _make_folder(path.parent)
    for path in (Path(p) for p in folders if p is not None):
        _make_folder(path)


def write_json(path, document):
    """Write ``document`` (JSON-able) to ``path``, indented, ending in a newline."""
    with open(path, 'w') as stream:
        json.dump(document, stream, indent=1)
        stream.write('\n')
