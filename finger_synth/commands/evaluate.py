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

"""``evaluate``: cross-validated estimation rate, finger error and smoothness, with baselines."""

import argparse
import os
from pathlib import Path
import sys

from finger_synth.commands.outputs import (fail, int_at_least, positive_int, prepare_outputs,
                                           skeleton_spec, write_json)

HELP = ('cross-validate the paper variant and baselines (leave one take out, k folds or '
        'blocks of takes): rates, finger error, smoothness (REPORT.json)')


def add_arguments(parser):
    """Add the evaluate options to ``parser``."""
    parser.add_argument('data_dirs', nargs='+', metavar='DATA_DIR',
                        help='directories of BVH takes (or .bvh files); without labels.csv '
                             'the estimation rates are left out (shown as -)')
    parser.add_argument('--protocol', default='loo', type=protocol_option,
                        metavar='loo|kfold:K|blocks:K',
                        help="'loo' (leave one take out, default), 'kfold:K', or 'blocks:K' "
                             '(each take cut into K consecutive blocks, leave one block out, '
                             'a 1 s guard between training and test frames; for unlabelled '
                             'real takes)')
    parser.add_argument('--report', metavar='REPORT.json', required=True,
                        help='write the figures here (its folder is created)')
    parser.add_argument('--plots', metavar='DIR',
                        help='write the PNG figures here (created)')
    parser.add_argument('--skeleton', type=skeleton_spec, metavar='PRESET|YAML',
                        help='joint mapping of the takes (default: detect a preset)')
    parser.add_argument('--hands', choices=('left', 'right', 'both'), default='both',
                        help='which hands to train and score (default %(default)s)')
    parser.add_argument('--sensor-seed', type=int_at_least(0), default=0,
                        help='base seed of the simulated sensor (take i uses seed + i)')
    parser.add_argument('--sensor-noise', choices=('kinect', 'none'), default='kinect',
                        help="simulated sensor: 'kinect' (SensorNoise defaults: jitter, drift, "
                             "inferred/lost joints, dropped frames) or 'none' (perfect)")
    parser.add_argument('--tune', choices=('none', 'inner'), default='inner',
                        help="'inner': choose our settings per fold by inner cross-validation "
                             "on the training takes (default); 'none': use the defaults")
    parser.add_argument('--inner-folds', type=int_at_least(2), default=3,
                        help="inner folds over each outer fold's training takes (default 3)")
    parser.add_argument('--inner-rounds', type=positive_int, default=1,
                        help='how many inner folds to run (default 1: one hold-out split; '
                             'set to --inner-folds for full inner cross-validation)')
    parser.add_argument('--no-baselines', action='store_true',
                        help='skip mean pose, nearest neighbour and segment search')
    parser.add_argument('--quiet', action='store_true', help='no progress on stderr')


def parse_protocol(text):
    """
    Return ``(kind, k)`` of an evaluate protocol: ('loo', None), ('kfold', K) or ('blocks', K).

    Raises argparse.ArgumentTypeError (a ValueError's sibling argparse reports as a usage
    error) naming ``text`` and the accepted forms.
    """
    kind, _, count = text.partition(':')
    if text == 'loo':
        return 'loo', None
    if kind in ('kfold', 'blocks') and count.isdigit() and int(count) >= 2:
        return kind, int(count)
    raise argparse.ArgumentTypeError(
        f"expected 'loo', 'kfold:K' or 'blocks:K' with K >= 2, got {text!r}")


def protocol_option(text):
    """Argparse ``type=`` of --protocol: ``text`` itself once :func:`parse_protocol` takes it."""
    parse_protocol(text)
    return text


def _folds(protocol_name, takes, data_dirs):
    """Return (takes, folds, sources): sources names each block's take for 'blocks:K'."""
    from finger_synth.learn import take_folds
    kind, k = parse_protocol(protocol_name)
    if kind == 'blocks':
        return take_folds.take_blocks(takes, k)
    if kind == 'kfold':
        if k > len(takes):
            # k_folds would quietly run fewer folds than REPORT.json's protocol says.
            raise ValueError(f'--protocol {protocol_name} needs at least {k} takes, '
                             f'{", ".join(map(str, data_dirs))} has {len(takes)}')
        return takes, take_folds.k_folds(len(takes), k), None
    return takes, take_folds.leave_one_out(len(takes)), None


def run(args):
    """Load the takes, cross-validate every method, write REPORT.json (and plots)."""
    for name in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
        os.environ.setdefault(name, '1')
    from finger_synth.evaluation import methods as methods_module
    from finger_synth.evaluation import protocol
    from finger_synth.evaluation import report as report_module
    from finger_synth.evaluation import tuning
    from finger_synth.learn.training import load_takes
    from finger_synth.sensor.simulator import SensorNoise

    progress = not args.quiet
    try:
        prepare_outputs(files=(args.report,), folders=(args.plots,))
        takes = load_takes(args.data_dirs, args.skeleton, progress=progress)
        takes, folds, sources = _folds(args.protocol, takes, args.data_dirs)
    except ValueError as error:
        return fail('evaluate', error)
    if len(takes) < 2 and sources is None:
        return fail('evaluate', f'{", ".join(map(str, args.data_dirs))}: --protocol '
                                f'{args.protocol} needs at least 2 takes, got {len(takes)} '
                                '(--protocol blocks:K cuts each take into K blocks)')
    fewest = min((len(train) for train, _ in folds), default=0)
    if args.tune == 'inner' and fewest < 2:
        # The inner cross-validation splits a fold's training takes: one take cannot be split.
        return fail('evaluate', f'--tune inner: a fold of --protocol {args.protocol} trains on '
                                f'{fewest} take, its inner folds need at least 2 (more takes '
                                'or blocks, or --tune none)')
    noise = SensorNoise() if args.sensor_noise == 'kinect' else SensorNoise.none()
    tuner = None
    if args.tune == 'inner':
        tuner = tuning.default_tuner(
            inner_folds=args.inner_folds, inner_rounds=args.inner_rounds,
            sensor_seed=args.sensor_seed + 1000, noise=noise,
            progress=(lambda line: print('evaluate: ' + line, file=sys.stderr, flush=True))
            if progress else None)
    methods = methods_module.default_methods(
        methods_module.OURS_TRAINING, methods_module.OURS_ESTIMATOR, tuner,
        baselines_too=not args.no_baselines)
    outputs = {} if args.plots else None
    result = protocol.evaluate(takes, methods, folds, hands=args.hands,
                               sensor_seed=args.sensor_seed, noise=noise, progress=progress,
                               keep_outputs=outputs, source_names=sources)
    result['protocol'] = args.protocol
    result['data'] = [str(Path(d)) for d in args.data_dirs]
    result['tune'] = args.tune
    result['sensor_noise'] = args.sensor_noise
    write_json(args.report, result)
    print(report_module.format_rate_table(result))
    print()
    print(report_module.format_motion_table(result))
    print()
    print(report_module.format_confusion(result))
    if args.plots:
        written = report_module.write_plots(result, takes, outputs, args.plots)
        if progress:
            for path in written:
                print('evaluate: wrote %s' % path, file=sys.stderr)
    return 0
