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

"""``python -m finger_synth demo``: the whole system on the embedded synthetic data."""

import os
from pathlib import Path
import sys

from finger_synth.commands.outputs import fail, int_at_least, prepare_outputs

HELP = ('generate the corpus, train, play a held-out take through the ROS graph, and write '
        'a bag, an animation, plots and a summary')


def add_arguments(parser):
    """Add the demo command's options to ``parser``."""
    parser.add_argument('--out', type=Path, default=Path('out/demo'),
                        help='output folder (default: out/demo); earlier demo files in it '
                             'are replaced')
    parser.add_argument('--hold-out', default='rep01',
                        help='corpus take kept out of training and played (default: rep01)')
    parser.add_argument('--seed', type=int_at_least(0), default=0, help='corpus and sensor seed')
    parser.add_argument('--quick', action='store_true',
                        help='reduced run for tests: 3 takes, 12 s of the held-out take')
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap',
                        help='storage of the demo bag (default: mcap)')
    parser.add_argument('--readme-frame', type=Path, default=None, metavar='PNG',
                        help='also write a small animation frame there (the README picture)')
    parser.add_argument('--verbose', action='store_true',
                        help="forward the ROS processes' logs to stderr")


def run(args):
    """Run the demo; print the summary; return 0, or 1 naming the stage that failed."""
    # DDS stays on this machine, in a domain of its own, unless the caller chose otherwise.
    from finger_synth.nodes.local_discovery import keep_discovery_local
    keep_discovery_local()
    os.environ.setdefault('ROS_DOMAIN_ID', str(51 + os.getpid() % 51))
    for name in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
        os.environ.setdefault(name, '1')
    from finger_synth.demo.run import check_hold_out, DemoOptions, run_demo, StageError
    try:
        check_hold_out(args.hold_out, args.quick)
    except ValueError as error:
        return fail('demo', f'--hold-out: {error}')
    try:
        prepare_outputs(files=(args.readme_frame,), folders=(args.out,))
    except ValueError as error:
        return fail('demo', error)
    options = DemoOptions(out=args.out, hold_out=args.hold_out, seed=args.seed,
                          quick=args.quick, storage=args.storage,
                          readme_frame=args.readme_frame, verbose=args.verbose)
    try:
        text, _ = run_demo(options)
    except StageError as error:
        print(f'demo: {error}', file=sys.stderr)
        return 1
    print(text)
    return 0
