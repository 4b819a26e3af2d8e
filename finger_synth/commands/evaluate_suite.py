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

"""``evaluate-suite``: every corpus (both styles, two seeds) and real takes in one run."""

import argparse
import contextlib
import io
import json
import os
from pathlib import Path
import sys
import time

from finger_synth.commands.outputs import fail, prepare_outputs

HELP = ('evaluate every synthetic corpus (both styles, seeds 0 and 1) and real takes in one '
        'run: one table, SUITE.json, suite.png')


def add_arguments(parser):
    """Add the evaluate-suite options to ``parser``."""
    parser.add_argument('--out', required=True, metavar='DIR',
                        help='corpora, per-entry reports and the suite files go here')
    parser.add_argument('--real-mocap', metavar='PATH',
                        help='a real BVH take or a folder of them (unlabelled), each evaluated '
                             'with --protocol blocks:K')
    parser.add_argument('--real-blocks', type=int, default=4, metavar='K',
                        help='consecutive blocks per real take (default 4)')
    parser.add_argument('--styles', default='joerg,solo',
                        help='corpus styles, comma-separated (default joerg,solo)')
    parser.add_argument('--seeds', default='0,1', help='corpus seeds (default 0,1)')
    parser.add_argument('--tune', choices=('none', 'inner'), default='none',
                        help="evaluate's --tune: 'none' (default) scores the defaults every "
                             "corpus shares; 'inner' tunes per fold")
    parser.add_argument('--no-baselines', action='store_true',
                        help='skip mean pose, nearest neighbour and segment search')
    # The counts are suite.reduced_corpora's (a test holds them equal); importing the suite
    # here would load matplotlib for every command's --help.
    parser.add_argument('--reduced', action='store_true',
                        help='tiny corpora (2 joerg takes, 12 solo takes, 30 fps): a quick '
                             'check that everything runs, not figures')
    parser.add_argument('--quiet', action='store_true', help='no progress on stderr')


def _list(text, convert, what):
    try:
        values = [convert(v) for v in text.split(',') if v.strip()]
    except ValueError:
        values = []
    if not values:
        raise ValueError(f'--{what}: expected a comma-separated list, got {text!r}')
    return values


def command_evaluator(tune, baselines, quiet):
    """
    Return ``evaluate(data, protocol, report_path) -> report`` running the evaluate command.

    Its tables go to ``<report>.txt`` (the suite prints its own); its progress to stderr. A
    refused run (exit status 2: a protocol this build lacks, too few takes) raises
    :class:`~finger_synth.evaluation.suite.EntrySkipped`.
    """
    from finger_synth.commands import evaluate as evaluate_command
    from finger_synth.evaluation.suite import EntrySkipped

    parser = argparse.ArgumentParser(prog='evaluate')
    evaluate_command.add_arguments(parser)

    def evaluate(data, protocol, report_path):
        argv = [str(data), '--protocol', protocol, '--report', str(report_path),
                '--tune', tune]
        argv += ['--no-baselines'] if not baselines else []
        argv += ['--quiet'] if quiet else []
        tables = io.StringIO()
        try:
            parsed = parser.parse_args(argv)
        except SystemExit as refused:
            # argparse refuses a protocol evaluate does not know (it printed why).
            raise EntrySkipped(f'evaluate --protocol {protocol} exited with status '
                               f'{refused.code}') from None
        with contextlib.redirect_stdout(tables):
            status = int(evaluate_command.run(parsed) or 0)
        Path(str(report_path) + '.txt').write_text(tables.getvalue(), encoding='utf-8')
        if status != 0:
            raise EntrySkipped(f'evaluate --protocol {protocol} exited with status {status} '
                               '(its message is above)')
        with open(report_path, encoding='utf-8') as stream:
            return json.load(stream)

    return evaluate


def run(args):
    """Generate, evaluate, print the table; write SUITE.json, suite.txt and suite.png."""
    for name in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
        os.environ.setdefault(name, '1')
    from finger_synth.corpus.generator import STYLES
    from finger_synth.evaluation import suite

    try:
        prepare_outputs(folders=(args.out,))
        styles = _list(args.styles, str, 'styles')
        unknown = [s for s in styles if s not in STYLES]
        if unknown:
            raise ValueError(f'--styles: unknown {", ".join(unknown)} (styles: '
                             f'{", ".join(STYLES)})')
        seeds = _list(args.seeds, int, 'seeds')
        if args.real_blocks < 2:
            raise ValueError(f'--real-blocks must be >= 2, got {args.real_blocks}')
        corpora = (suite.reduced_corpora if args.reduced else suite.default_corpora)(
            styles, seeds)
        entries = suite.plan(args.out, corpora, args.real_mocap, args.real_blocks)
    except ValueError as error:
        return fail('evaluate-suite', error)
    start = time.monotonic()
    evaluate = command_evaluator(args.tune, not args.no_baselines, args.quiet)
    document = suite.run_suite(entries, evaluate, args.out, progress=not args.quiet)
    document.update(tune=args.tune, reduced=args.reduced, styles=styles, seeds=seeds)
    written = suite.write_suite(document, args.out)
    print(suite.format_table(document))
    if not args.quiet:
        for path in written:
            print(f'evaluate-suite: wrote {path}', file=sys.stderr)
        print(f'evaluate-suite: {len(entries)} entries in {time.monotonic() - start:.0f} s',
              file=sys.stderr)
    return 0
