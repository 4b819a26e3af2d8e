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

"""``python -m finger_synth corpus``: write the synthetic labelled gesture corpus."""

import sys
import time

from finger_synth.commands.outputs import fail, int_at_least, prepare_outputs

HELP = 'write a synthetic labelled gesture corpus (BVH takes + labels.csv)'


def add_arguments(parser):
    """Add the corpus options to ``parser``."""
    parser.add_argument('--out', required=True, metavar='DIR',
                        help='output folder (created; same-named files are overwritten)')
    parser.add_argument('--seed', type=int_at_least(0), default=0,
                        help='corpus seed: the same seed writes identical files (default 0)')
    parser.add_argument('--style', choices=('joerg', 'solo'), default='joerg',
                        help="'joerg' (default): the 8 classes of Joerg et al., Vicon names, "
                             "metres, 120 fps; 'solo': 6 orientation-dominated one-hand "
                             'classes, one gesture per take, Mixamo names, centimetres, 60 fps')
    parser.add_argument('--takes', type=int, default=None, metavar='N',
                        help='joerg: protocol takes rep01..repNN, each with every class once '
                             '(default 8); solo: one-gesture takes take01..takeNN (default 30)')
    parser.add_argument('--freeform', type=int, default=None, metavar='M',
                        help='joerg only: freeform takes free01..freeMM chaining gestures '
                             '(default 2)')
    parser.add_argument('--fps', type=float, default=None,
                        help='frame rate of the takes (default: the style rate, 120 or 60)')
    parser.add_argument('--quiet', action='store_true', help='no progress on stderr')


def run(args):
    """Generate the corpus; return 0, or 2 with a message for bad options or output."""
    from finger_synth.corpus.generator import generate_corpus, LABELS_FILE, style_takes

    try:
        prepare_outputs(folders=(args.out,))
    except ValueError as error:
        return fail('corpus', error)
    n_takes, n_freeform = args.takes or 0, args.freeform or 0
    if n_takes < 0 or n_freeform < 0 or (args.takes is not None and args.freeform is not None
                                         and n_takes + n_freeform == 0):
        return fail('corpus', '--takes and --freeform must be >= 0 and not both 0')
    if args.fps is not None and not args.fps > 0:
        return fail('corpus', f'--fps must be > 0, got {args.fps}')
    try:
        takes = style_takes(args.style, args.takes, args.freeform)
    except ValueError as error:
        return fail('corpus', f'--style {args.style}: {error}')
    start = time.monotonic()
    try:
        paths = generate_corpus(args.out, seed=args.seed, progress=not args.quiet,
                                takes=takes, fps=args.fps, style=args.style)
    except OSError as exc:
        return fail('corpus', f'cannot write {args.out}: {exc.strerror or exc}')
    if not args.quiet:
        print(f"corpus: wrote {len(paths)} take{'' if len(paths) == 1 else 's'} and "
              f'{LABELS_FILE} to {args.out} '
              f'in {time.monotonic() - start:.1f} s (synthetic data)', file=sys.stderr)
    return 0
