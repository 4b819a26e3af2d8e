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
The one command-line entry: ``python -m finger_synth <command>``.

Each subcommand lives in its own module under :mod:`finger_synth.commands` (its name with
``-`` as ``_``), which defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``.
"""

import argparse
import importlib
import sys

# Module names under finger_synth.commands, in the order a user meets them.
COMMANDS = ('corpus', 'train', 'evaluate', 'evaluate-suite', 'bench', 'bag', 'demo',
            'rviz-config')


def build_parser():
    """Return the top-level argparse parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog='python -m finger_synth',
        description='Real-time finger motion synthesis from tracked arm motion.')
    subparsers = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for name in COMMANDS:
        module = _command(name)
        _fill(subparsers.add_parser(name, help=module.HELP, description=module.HELP), module)
    return parser


def _command(name):
    return importlib.import_module('finger_synth.commands.' + name.replace('-', '_'))


def _fill(parser, module):
    module.add_arguments(parser)
    parser.set_defaults(_run=module.run)
    return parser


def main(argv=None, parser=None):
    """Parse ``argv`` (default ``sys.argv[1:]``), run the subcommand, return its exit code."""
    args = (parser or build_parser()).parse_args(argv)
    return int(args._run(args) or 0)


def console_script(name):
    """Return the console script of subcommand ``name`` in setup.py: ``finger_synth_<name>``."""
    return 'finger_synth_' + name.replace('-', '_')


def console_main(name):
    """
    Return a console-script entry that runs subcommand ``name`` (for ``ros2 run``).

    It parses with the subcommand's parser alone, named as the script, as the tools do
    (``finger_synth_latency_bench``): a user who typed ``finger_synth_train`` is not shown
    the usage of ``python -m finger_synth train``, nor of ``python -m finger_synth``.
    """
    def entry():
        module = _command(name)
        parser = argparse.ArgumentParser(prog=console_script(name), description=module.HELP)
        return main(sys.argv[1:], _fill(parser, module))
    return entry


corpus_main = console_main('corpus')
train_main = console_main('train')
evaluate_main = console_main('evaluate')
evaluate_suite_main = console_main('evaluate-suite')
bench_main = console_main('bench')
bag_main = console_main('bag')
demo_main = console_main('demo')
rviz_config_main = console_main('rviz-config')
