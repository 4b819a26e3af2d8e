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

"""``train``: BVH takes (+ labels.csv) in, a finger model file out (paper sections 3-4)."""

import json
import re

from finger_synth.commands.outputs import (fail, int_at_least, positive_int, prepare_outputs,
                                           skeleton_spec)

HELP = 'train a finger model from BVH takes (segments, clusters, hierarchical HMM)'


def add_arguments(parser):
    """Add the train options to ``parser``."""
    parser.add_argument('data_dirs', nargs='+', metavar='DATA_DIR',
                        help='directory of BVH takes with an optional labels.csv (or .bvh '
                             'files)')
    parser.add_argument('--out', required=True, metavar='MODEL',
                        help='model file to write (.npz; its folder is created)')
    parser.add_argument('--skeleton', type=skeleton_spec, default=None, metavar='PRESET|YAML',
                        help='joint mapping: a preset (vicon, mixamo) or a YAML file '
                             '(default: detect the preset from the joint names)')
    parser.add_argument('--hands', choices=('right', 'left', 'both'), default='both',
                        help='which hands to model (default %(default)s)')
    parser.add_argument('--static-threshold', type=float, default=None, metavar='SPEED',
                        help='wrist speed below which a hand is static (phase P3), arm '
                             'lengths per second (default 0.12)')
    parser.add_argument('--min-length', type=int, default=None, metavar='FRAMES',
                        help='shortest segment in frames at 30 Hz (default 4)')
    parser.add_argument('--max-clusters', type=int, default=None, metavar='K',
                        help='largest number of clusters tried per phase (default 24)')
    parser.add_argument('--member-fingers', choices=('own', 'representative'), default=None,
                        help="'representative' trains each state on the representative's "
                             "fingers only (the paper's single output per cluster); "
                             "default 'own'")
    parser.add_argument('--scale', type=float, default=None,
                        help='BVH units to metres (default: 1, or 0.01 for centimetre files)')
    parser.add_argument('--seed', type=int_at_least(0), default=None,
                        help='k-means seed (default 0)')
    parser.add_argument('--params', default=None, metavar='JSON',
                        help='JSON file of training parameters (TrainingParams fields); the '
                             'options above override it')
    parser.add_argument('--workers', type=positive_int, default=None, metavar='N',
                        help='processes that compute features and cluster phases (default: 2, '
                             'at most the CPUs, from 30,000 frames, else 1) and run the ridge '
                             "share's inner folds (default: 2 from 7,500 frames); the model is "
                             'the same for any number')
    parser.add_argument('--summary-json', default=None, metavar='PATH',
                        help='also write the training summary as JSON (folder created)')
    parser.add_argument('--quiet', action='store_true', help='no progress on stderr')


def _read_params(path):
    """Return (parameters, the file's text) of a --params file ({} and '' without one)."""
    if not path:
        return {}, ''
    try:
        with open(path, encoding='utf-8') as stream:
            text = stream.read()
    except OSError as error:
        raise ValueError(f'{path}: cannot read: {error.strerror or error}') from None
    except UnicodeDecodeError:
        raise ValueError(f'{path}: not UTF-8 text') from None
    try:
        params = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f'{path}:{error.lineno}: not valid JSON: {error.msg}') from None
    if not isinstance(params, dict):
        raise ValueError(f'{path}:1: expected a JSON object of parameters')
    return params, text


def _overrides(args):
    """Return the training parameters given as options, by field."""
    overrides = {'static_threshold': args.static_threshold, 'min_length': args.min_length,
                 'max_clusters': args.max_clusters, 'member_fingers': args.member_fingers,
                 'scale': args.scale, 'seed': args.seed}
    return {k: v for k, v in overrides.items() if v is not None}


def _key_line(text, key):
    """Return the line of ``"key":`` in a JSON text (1 when not found)."""
    found = re.search(r'"%s"\s*:' % re.escape(key), text)
    return text.count('\n', 0, found.start()) + 1 if found else 1


def _param_error(args, error, text, overrides):
    """Return ``<file>:<line>: <field>: <reason>`` (or ``--option: <reason>``)."""
    if error.field in overrides:
        return f'--{error.field.replace("_", "-")}: {error.reason}'
    return f'{args.params}:{_key_line(text, error.field)}: {error.field}: {error.reason}'


def run(args):
    """Train, write the model, print the summary; return 0, or 2 on bad input."""
    from finger_synth.learn import training, training_params, training_summary
    from finger_synth.learn.model_file import save_model

    try:
        prepare_outputs(files=(args.out, args.summary_json))
        params, text = _read_params(args.params)
        overrides = _overrides(args)
        try:
            params = training_params.TrainingParams.from_dict(dict(params, **overrides))
        except training_params.TrainingParamError as error:
            raise ValueError(_param_error(args, error, text, overrides)) from None
        model = training.train(args.data_dirs, skeleton=args.skeleton, hands=args.hands,
                               params=params, progress=not args.quiet, workers=args.workers)
    except (ValueError, OSError) as error:
        return fail('train', error)
    try:
        save_model(model, args.out)
    except (ValueError, OSError) as error:
        return fail('train', f'cannot write {args.out}: {error}')
    summary = model.metadata['summary']
    print(training_summary.format_summary(summary))
    print(f'model: {args.out}')
    if args.summary_json:
        with open(args.summary_json, 'w', encoding='utf-8') as stream:
            stream.write(training_summary.summary_json(summary) + '\n')
    return 0
