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

"""The ``train`` subcommand: a model file and a summary, or exit 2 with a clear message."""

import json

from finger_synth import cli
from finger_synth.commands import outputs
from finger_synth.learn.features import HandFeatureSpec
from finger_synth.learn.model_file import load_model
from finger_synth.motion import angle_jumps
import pytest
from test_learn_training import write_corpus


@pytest.fixture(scope='module')
def data(tmp_path_factory):
    return write_corpus(tmp_path_factory.mktemp('train_cli') / 'data', n_takes=2, seed=1)


def test_train_writes_a_model_and_prints_the_summary(data, tmp_path, capsys):
    # Both files in folders that do not exist yet: the command creates them.
    out = tmp_path / 'models' / 'model.npz'
    summary_path = tmp_path / 'summaries' / 'summary.json'
    code = cli.main(['train', str(data), '--out', str(out), '--skeleton', 'vicon',
                     '--hands', 'right', '--static-threshold', '0.1', '--summary-json',
                     str(summary_path)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert 'loading take 1/2' in captured.err and 'right P1:' in captured.err
    for text in ('takes: 2', 'segments', 'clusters', 'frame-states: right', 'training time'):
        assert text in captured.out
    model = load_model(out)
    assert set(model.hands) == {'right'}
    assert model.training_params['static_threshold'] == 0.1
    assert HandFeatureSpec.from_dict(model.feature_spec).n_features == \
        model.hands['right'].n_hand_features
    summary = json.loads(summary_path.read_text())
    assert summary['hands']['right']['states'] == model.hands['right'].n_states_


def test_params_file_and_quiet(data, tmp_path, capsys):
    params = tmp_path / 'params.json'
    params.write_text(json.dumps({'member_fingers': 'representative', 'min_length': 5}))
    out = tmp_path / 'model.npz'
    code = cli.main(['train', str(data), '--out', str(out), '--hands', 'left', '--params',
                     str(params), '--min-length', '6', '--quiet'])
    captured = capsys.readouterr()
    assert code == 0 and captured.err == ''
    model = load_model(out)
    assert model.training_params['member_fingers'] == 'representative'
    assert model.training_params['min_length'] == 6


LABEL_ROWS = {
    'labels_short_row': 'take00,wave\n',
    # take00 has far fewer than 100,000 frames.
    'label_past_end': 'take00,,0,9\ntake00,wave,10,100883\n',
    'label_start_past_end': 'take00,wave,100000,100883\n',
    'label_unknown_take': 'take00,wave,1,3\nother,wave,1,3\n',
}
PARAM_FILES = {
    'unknown_param': '{"colour": "red"}',
    'list_param': '{\n  "seed": 1,\n  "max_clusters": [3]\n}\n',
    'text_param': '{"min_length": "abc"}',
}


@pytest.mark.parametrize('case, expected', [
    ('missing_dir', 'nowhere: no such file or directory'),
    ('not_bvh', 'notes.txt: not a directory of BVH takes or a .bvh file'),
    ('labels_short_row', 'labels.csv:2: expected 4 fields'),
    ('bad_params', 'params.json:1: not valid JSON'),
    ('unknown_param', 'params.json:1: colour: unknown training parameter'),
    ('list_param', 'params.json:3: max_clusters: bad value [3] (expected an integer >= 1)'),
    ('text_param', "params.json:1: min_length: bad value 'abc'"),
    ('bad_option', '--min-length: bad value 0'),
    ('label_past_end', 'labels.csv:3: end_frame: 100883 is past the end of take'),
    ('label_start_past_end', 'labels.csv:2: start_frame: 100000 is past the end of take'),
    ('label_unknown_take', "labels.csv:3: file: take 'other' is not in the directory"),
    ('out_dir_is_a_file', 'blocker: exists and is not a folder'),
])
def test_bad_input_exits_2_with_a_message(data, tmp_path, capsys, case, expected):
    args = ['train', str(data), '--out', str(tmp_path / 'm.npz'), '--quiet']
    if case == 'missing_dir':
        args[1] = str(tmp_path / 'nowhere')
    elif case == 'not_bvh':
        args[1] = str(tmp_path / 'notes.txt')
        (tmp_path / 'notes.txt').write_text('')
    elif case.startswith('label'):
        bad = tmp_path / 'bad'
        bad.mkdir()
        (bad / 'take00.bvh').write_bytes((data / 'take00.bvh').read_bytes())
        (bad / 'labels.csv').write_text('file,class,start_frame,end_frame\n' + LABEL_ROWS[case])
        args[1] = str(bad)
    elif case == 'bad_params':
        (tmp_path / 'params.json').write_text('{"seed": ')
        args += ['--params', str(tmp_path / 'params.json')]
    elif case in PARAM_FILES:
        (tmp_path / 'params.json').write_text(PARAM_FILES[case])
        args += ['--params', str(tmp_path / 'params.json')]
    elif case == 'bad_option':
        args += ['--min-length', '0']
    elif case == 'out_dir_is_a_file':
        (tmp_path / 'blocker').write_text('')
        args[3] = str(tmp_path / 'blocker' / 'm.npz')
    code = cli.main(args)
    captured = capsys.readouterr()
    assert code == 2
    assert captured.err.startswith('train: error: ') and expected in captured.err, captured.err
    assert 'Traceback' not in captured.err


@pytest.mark.parametrize('command', ['train', 'evaluate', 'bag', 'angle_jumps'])
def test_an_unknown_skeleton_is_a_usage_error_before_any_take_is_loaded(data, tmp_path, capsys,
                                                                        command):
    take = str(data / 'take00.bvh')
    main, args = {
        'train': (cli.main, ['train', str(data), '--out', str(tmp_path / 'm.npz'),
                             '--skeleton', 'nosuchrig']),
        'evaluate': (cli.main, ['evaluate', str(data), '--report', str(tmp_path / 'r.json'),
                                '--skeleton', 'nosuchrig']),
        'bag': (cli.main, ['bag', '--take', take, '--out', str(tmp_path / 'bag'),
                           '--mapping', 'nosuchrig']),
        'angle_jumps': (angle_jumps.main, [take, '--skeleton', 'nosuchrig']),
    }[command]
    with pytest.raises(SystemExit) as stopped:
        main(args)
    err = capsys.readouterr().err
    assert stopped.value.code == 2
    option = '--mapping' if command == 'bag' else '--skeleton'
    assert (f"error: argument {option}: 'nosuchrig' is neither a preset (vicon, mixamo) nor a "
            'YAML file') in err, err
    assert 'loading take' not in err and not (tmp_path / 'm.npz').exists()
    # A preset and an existing mapping file pass the check (what they map is checked later).
    mapping = tmp_path / 'rig.yaml'
    mapping.write_text('preset: vicon\n')
    for good in ('vicon', str(mapping)):
        assert outputs.skeleton_spec(good) == good
