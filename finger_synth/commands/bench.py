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
``bench``: per-frame cost against model size, beside a literal loop and hmmlearn.

``bench --train``: training time and peak memory against the number of segments instead.
"""

import os
import tempfile

from finger_synth.commands.outputs import (fail, finite_float, int_at_least, positive_int,
                                           prepare_outputs, write_json)

HELP = ('measure per-frame filter cost against number of segments (paper table 2), or with '
        '--train the training time and memory')
DEFAULT_TRAIN_TAKES = '10,30,100,300,900'

DEFAULT_SEGMENTS = '2,4,8,16,32,64,128,256,512'
DEFAULT_LARGE = '2048,8192,32768'


def _sizes(text):
    try:
        values = [int(part) for part in text.split(',') if part.strip()]
    except ValueError:
        raise ValueError('expected comma-separated integers, got %r' % text) from None
    if any(v < 1 for v in values):
        raise ValueError('segment counts must be >= 1, got %r' % text)
    return values


def add_arguments(parser):
    """Add the bench options to ``parser``."""
    parser.add_argument('--segments', default=DEFAULT_SEGMENTS,
                        help='sizes run by all implementations (default %(default)s)')
    parser.add_argument('--large-segments', default=DEFAULT_LARGE,
                        help='sizes run by finger_synth only; "" for none '
                             '(default %(default)s)')
    parser.add_argument('--frames-per-segment', type=positive_int, default=20,
                        help='frame-states per sub-model (default %(default)s)')
    parser.add_argument('--hand-features', type=positive_int, default=20,
                        help='hand features per frame (default %(default)s, as the default '
                             'feature specification)')
    parser.add_argument('--frames', type=positive_int, default=300,
                        help='frames timed per size for finger_synth (default %(default)s)')
    parser.add_argument('--reference-frames', type=positive_int, default=20,
                        help='frames timed per size for each reference (default %(default)s)')
    parser.add_argument('--reference-seconds', type=finite_float(0, inclusive=False),
                        default=15.0,
                        help='time budget per reference and size (default %(default)s)')
    parser.add_argument('--exact', action='store_true',
                        help='run finger_synth without pruning (prune_threshold=0, '
                             'output_threshold=0): the full recursion over every state')
    parser.add_argument('--stream', default='realistic',
                        help='input streams timed for finger_synth, comma-separated: '
                             '"realistic" (the model\'s own chains, default thresholds) and/or '
                             '"worst" (every state carries mass on every frame: broad model, '
                             'input at the centre, exact thresholds); each its own rows '
                             '(default %(default)s)')
    parser.add_argument('--no-references', action='store_true',
                        help='time finger_synth only')
    parser.add_argument('--train', action='store_true',
                        help='measure training instead: time and peak memory against the '
                             'number of segments, each size in a fresh process, on augmented '
                             'copies of the default corpus (or of --data)')
    parser.add_argument('--train-takes', default=DEFAULT_TRAIN_TAKES,
                        help='with --train: augmented takes per size, about 110 segments '
                             'each (default %(default)s)')
    parser.add_argument('--data', metavar='DIR',
                        help='with --train: source takes (default: the default corpus, '
                             'generated into a temporary folder)')
    parser.add_argument('--workers', type=positive_int, default=None,
                        help='with --train: training processes (default: train_workers '
                             'decides, 2 from 30,000 frames)')
    parser.add_argument('--seed', type=int_at_least(0), default=0,
                        help='seed of the synthetic model and input stream, or with --train '
                             'of the take augmentation (default %(default)s)')
    parser.add_argument('--report', metavar='BENCH.json',
                        help='write the rows as JSON here (its folder is created)')
    parser.add_argument('--quiet', action='store_true', help='no progress on stderr')


def _run_train(args):
    from finger_synth.evaluation import train_bench

    try:
        takes = _sizes(args.train_takes)
    except ValueError as error:
        return fail('bench', f'--train-takes: {error}')
    with tempfile.TemporaryDirectory(prefix='bench_corpus_') as scratch:
        data = args.data
        if data is None:
            from finger_synth.corpus.generator import generate_corpus
            data = scratch
            generate_corpus(data, seed=0, progress=False)
        result = train_bench.run_train_bench(data, takes, seed=args.seed,
                                             workers=args.workers, progress=not args.quiet)
    print(train_bench.format_train_table(result))
    if args.report:
        write_json(args.report, result)
    return 0


def run(args):
    """Run the benchmark on one thread, print the table, write the JSON; return 0."""
    for name in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
        os.environ.setdefault(name, '1')
    try:
        prepare_outputs(files=(args.report,))
    except ValueError as error:
        return fail('bench', error)
    if args.train:
        return _run_train(args)
    from threadpoolctl import threadpool_limits

    from finger_synth.evaluation import bench
    try:
        segments = _sizes(args.segments)
        large = _sizes(args.large_segments)
    except ValueError as error:
        return fail('bench', error)
    streams = [part.strip() for part in args.stream.split(',') if part.strip()]
    if not streams or set(streams) - set(bench.STREAMS):
        return fail('bench', f'--stream: expected a comma-separated subset of '
                             f'{",".join(bench.STREAMS)}, got {args.stream!r}')
    if args.no_references:
        segments, large = [], sorted(set(segments + large))
    estimator_kwargs = ({'prune_threshold': 0.0, 'output_threshold': 0.0} if args.exact
                        else None)
    with threadpool_limits(limits=1):
        result = bench.run_bench(
            segments, large, frames_per_segment=args.frames_per_segment,
            n_hand=args.hand_features, n_frames=args.frames,
            reference_frames=args.reference_frames,
            reference_seconds=args.reference_seconds, seed=args.seed,
            estimator_kwargs=estimator_kwargs, progress=not args.quiet, streams=streams)
    result['settings']['estimator'] = estimator_kwargs or 'FingerEstimator defaults'
    print(bench.format_table(result))
    for stream in streams:
        fit = bench.linear_fit(result['rows'], stream=stream)
        if fit is None:
            continue
        key = ('finger_synth_linear_fit' if stream == 'realistic'
               else 'finger_synth_%s_linear_fit' % stream)
        result[key] = {'intercept_ms': fit[0], 'ms_per_1000_states': fit[1] * 1e3,
                       'worst_relative_residual': fit[2]}
        print('finger_synth (%s) median ms ~ %.3f + %.4f per 1000 states '
              '(worst residual %.0f %%)' % (stream, fit[0], fit[1] * 1e3, fit[2] * 100))
    if args.report:
        write_json(args.report, result)
    return 0
