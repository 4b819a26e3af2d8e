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

"""The offline commands: output folders made (or refused) before any work, usage errors, help."""

import argparse
from pathlib import Path
import re
import sys

from finger_synth import cli
from finger_synth.evaluation import report
from finger_synth.motion import angle_jumps
import pytest


# (command line with OUT for the output path, the output's role): every output option of the
# offline commands. Each line also has a bad input that the command only reaches after its
# outputs are ready, so the folder must exist although the command fails.
OUTPUT_FILES = [
    (['evaluate', 'NOWHERE', '--report', 'OUT'], 'file'),
    (['evaluate', 'NOWHERE', '--report', 'r.json', '--plots', 'OUT'], 'folder'),
    (['train', 'NOWHERE', '--out', 'OUT'], 'file'),
    (['train', 'NOWHERE', '--out', 'm.npz', '--summary-json', 'OUT'], 'file'),
    (['bench', '--stream', 'bogus', '--report', 'OUT'], 'file'),
    (['bench', '--train', '--train-takes', 'x', '--report', 'OUT'], 'file'),
    (['corpus', '--takes', '0', '--freeform', '0', '--out', 'OUT'], 'folder'),
    (['evaluate-suite', '--styles', 'bogus', '--out', 'OUT'], 'folder'),
    (['bag', '--take', 'NOWHERE', '--out', 'OUT'], 'bag'),
]


def _argv(line, tmp_path, out):
    return [str(tmp_path / 'nowhere') if a == 'NOWHERE' else
            str(out) if a == 'OUT' else
            str(tmp_path / a) if a.endswith(('.json', '.npz')) else a for a in line]


@pytest.mark.parametrize('line, role', OUTPUT_FILES)
def test_output_folders_are_created_before_the_work(tmp_path, capsys, line, role):
    out = tmp_path / 'missing' / 'deeper' / ('o' if role in ('folder', 'bag') else 'o.json')
    code = cli.main(_argv(line, tmp_path, out))
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f'{line[0]}: error: '), err
    assert 'Traceback' not in err
    assert (out if role == 'folder' else out.parent).is_dir()


@pytest.mark.parametrize('line, role', OUTPUT_FILES)
def test_a_file_in_the_way_is_refused_at_once(tmp_path, capsys, line, role):
    blocker = tmp_path / 'blocker'
    blocker.write_text('not a folder')
    out = blocker if role == 'folder' else blocker / 'o'
    code = cli.main(_argv(line, tmp_path, out))
    err = capsys.readouterr().err
    assert code == 2
    if role == 'bag':
        assert err == f'bag: error: {out.parent}: exists and is not a folder\n'
    else:
        assert err == f'{line[0]}: error: {blocker}: exists and is not a folder\n'


def test_an_existing_folder_as_output_file_is_refused(tmp_path, capsys):
    assert cli.main(['train', str(tmp_path / 'nowhere'), '--out', str(tmp_path)]) == 2
    assert capsys.readouterr().err == \
        f'train: error: {tmp_path}: is a folder, expected a file name\n'


def test_demo_refuses_an_out_that_is_a_file(tmp_path, capsys):
    blocker = tmp_path / 'blocker'
    blocker.write_text('')
    assert cli.main(['demo', '--out', str(blocker)]) == 2
    assert capsys.readouterr().err == f'demo: error: {blocker}: exists and is not a folder\n'


def test_demo_refuses_an_unknown_hold_out_before_generating(tmp_path, capsys):
    out = tmp_path / 'demo'
    assert cli.main(['demo', '--hold-out', 'rep99', '--quick', '--out', str(out)]) == 2
    assert capsys.readouterr().err == \
        "demo: error: --hold-out: no take 'rep99' (takes: rep01, rep02, rep03)\n"
    assert not out.exists()


@pytest.mark.parametrize('command', [['train', 'NOWHERE', '--out', 'm.npz'],
                                     ['bench', '--train']])
@pytest.mark.parametrize('workers', ['0', '-2', 'two'])
def test_workers_must_be_positive_at_parse_time(tmp_path, capsys, command, workers):
    with pytest.raises(SystemExit) as exit_:
        cli.main(_argv(command, tmp_path, None) + ['--workers', workers])
    assert exit_.value.code == 2
    assert (f'{command[0]}: error: argument --workers: expected an integer >= 1, '
            f'got {workers!r}') in capsys.readouterr().err
    assert not (tmp_path / 'm.npz').exists()


@pytest.mark.parametrize('protocol', ['kfold3', 'kfold:1', 'blocks:x', 'loo:2', 'blocks:'])
def test_a_bad_protocol_is_a_usage_error_before_loading(tmp_path, capsys, protocol):
    with pytest.raises(SystemExit) as exit_:
        cli.main(['evaluate', str(tmp_path / 'nowhere'), '--report', str(tmp_path / 'r.json'),
                  '--protocol', protocol])
    err = capsys.readouterr().err
    assert exit_.value.code == 2
    assert ("evaluate: error: argument --protocol: expected 'loo', 'kfold:K' or 'blocks:K' "
            f'with K >= 2, got {protocol!r}') in err


@pytest.mark.parametrize('protocol', ['loo', 'kfold:2', 'blocks:4'])
def test_good_protocols_parse(protocol):
    args = cli.build_parser().parse_args(['evaluate', 'd', '--report', 'r', '--protocol',
                                          protocol])
    assert args.protocol == protocol


def test_kfold_with_more_folds_than_takes_is_refused_before_training(tmp_path, capsys):
    from test_learn_training import write_corpus
    data = write_corpus(tmp_path / 'data', n_takes=3, seed=0)
    report_path = tmp_path / 'r.json'
    code = cli.main(['evaluate', str(data), '--report', str(report_path), '--protocol',
                     'kfold:9', '--quiet'])
    assert code == 2
    assert capsys.readouterr().err == \
        f'evaluate: error: --protocol kfold:9 needs at least 9 takes, {data} has 3\n'
    assert not report_path.exists()


def test_one_take_is_refused_naming_the_folder_and_the_blocks_protocol(tmp_path, capsys):
    from test_learn_training import write_corpus
    data = write_corpus(tmp_path / 'data', n_takes=1, seed=0)
    assert cli.main(['evaluate', str(data), '--report', str(tmp_path / 'r.json'),
                     '--quiet']) == 2
    assert capsys.readouterr().err == (
        f'evaluate: error: {data}: --protocol loo needs at least 2 takes, got 1 '
        '(--protocol blocks:K cuts each take into K blocks)\n')


def test_inner_tuning_on_folds_of_one_training_take_is_refused(tmp_path, capsys):
    # It trained the first fold's model, then raised TrainingDataError out of the tuner.
    from test_learn_training import write_corpus
    data = write_corpus(tmp_path / 'data', n_takes=2, seed=0)
    report_path = tmp_path / 'r.json'
    assert cli.main(['evaluate', str(data), '--report', str(report_path), '--quiet']) == 2
    assert capsys.readouterr().err == (
        'evaluate: error: --tune inner: a fold of --protocol loo trains on 1 take, its inner '
        'folds need at least 2 (more takes or blocks, or --tune none)\n')
    assert not report_path.exists()


@pytest.mark.parametrize('option, value, minimum', [
    ('--inner-folds', '1', 2), ('--inner-folds', '-1', 2), ('--inner-rounds', '0', 1),
    ('--inner-rounds', '-1', 1)])
def test_inner_fold_counts_are_checked_by_argparse(tmp_path, capsys, option, value, minimum):
    # 0 folds raised numpy's 'number sections must be larger than 0' after loading; -1 rounds
    # dropped the last inner fold and 0 ran them all.
    with pytest.raises(SystemExit) as stopped:
        cli.main(['evaluate', str(tmp_path), '--report', str(tmp_path / 'r.json'), option,
                  value])
    assert stopped.value.code == 2
    assert (f'argument {option}: expected an integer >= {minimum}, got {value!r}'
            in capsys.readouterr().err)


@pytest.mark.parametrize('command, option, value, expected', [
    ('bench', '--frames-per-segment', '0', 'an integer >= 1'),
    ('bench', '--hand-features', '-1', 'an integer >= 1'),
    ('bench', '--frames', '0', 'an integer >= 1'),
    ('bench', '--reference-frames', '-1', 'an integer >= 1'),
    ('bench', '--reference-seconds', '0', 'a finite number > 0'),
    ('bench', '--reference-seconds', 'nan', 'a finite number > 0'),
    ('bag TAKE OUT', '--start-stamp', 'nan', 'a finite number >= 0'),
    ('bag TAKE OUT', '--start-stamp', '-1', 'a finite number >= 0'),
    ('bag TAKE OUT', '--scale', '-1', 'a finite number > 0'),
    ('bag TAKE OUT', '--scale', 'inf', 'a finite number > 0')])
def test_numeric_options_are_checked_by_argparse(capsys, command, option, value, expected):
    # bench took --frames 0 and timed nothing, raised numpy errors on --hand-features -1;
    # bag said 'cannot convert float NaN to integer' for --start-stamp nan.
    argv = command.replace('TAKE', '--take t.bvh').replace('OUT', '--out b').split()
    with pytest.raises(SystemExit) as stopped:
        cli.main(argv + [option, value])
    assert stopped.value.code == 2
    assert (f'argument {option}: expected {expected}, got {value!r}'
            in capsys.readouterr().err)


def _parsers():
    parser = cli.build_parser()
    subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return list(subparsers.choices.items()) + [('angle_jumps', angle_jumps._parser())]


@pytest.mark.parametrize('name, parser', _parsers(), ids=lambda p: p if isinstance(p, str)
                         else '')
def test_every_option_has_help_and_no_rest_markup(name, parser):
    undocumented = [a.dest for a in parser._actions if not a.help]
    assert not undocumented, f'{name}: no help for {undocumented}'
    assert '``' not in parser.format_help()


def test_evaluate_help_says_what_it_does():
    evaluate = ' '.join(dict(_parsers())['evaluate'].format_help().split())
    assert 'k folds' in evaluate and 'without labels.csv' in evaluate


def test_angle_jumps_reports_a_truncated_take(tmp_path, capsys):
    take = tmp_path / 'bad.bvh'
    take.write_text('HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n')
    assert angle_jumps.main([str(take)]) == 2
    err = capsys.readouterr().err
    assert err.startswith('angle_jumps: error: ') and str(take) in err
    assert 'Traceback' not in err and len(err.splitlines()) == 1


def test_negligible_figures_print_as_about_zero():
    figures = {'estimation_rate': 0.0, 'finger_rmse_deg': 3.25, 'finger_p95_deg': 0.0,
               'jerk_ratio': 4.98e-28}
    table = report.format_rate_table(dict(figures, method='mean', baselines={}))
    row = table.splitlines()[1].split()
    assert row == ['mean', '0.0', '%', '3.25', '0.00', '~0']
    motion = report.format_motion_table({'method': 'mean', 'finger_corr': -3e-9,
                                         'finger_rmse_deg': 2e-6})
    assert motion.splitlines()[1].split() == ['mean', '0.00', '-', '~0', '-', '-']


def test_the_suite_skips_an_entry_whose_protocol_evaluate_refuses(tmp_path, capsys):
    from finger_synth.commands.evaluate_suite import command_evaluator
    from finger_synth.evaluation.suite import EntrySkipped

    evaluate = command_evaluator('none', baselines=False, quiet=True)
    with pytest.raises(EntrySkipped, match='kfold3 exited with status 2'):
        evaluate(tmp_path, 'kfold3', tmp_path / 'r.json')
    assert "got 'kfold3'" in capsys.readouterr().err


@pytest.mark.parametrize('command, option', [
    ('corpus OUT', '--seed'), ('demo', '--seed'), ('bag TAKE OUT', '--seed'),
    ('bench', '--seed'), ('train DATA', '--seed'), ('evaluate DATA', '--sensor-seed')])
def test_a_negative_seed_is_a_usage_error_naming_the_option(capsys, command, option):
    # numpy refuses negative seeds: caught by argparse, before any work, not deep in a stage.
    with pytest.raises(SystemExit) as stopped:
        cli.main(command.split() + [option, '-1'])
    assert stopped.value.code == 2
    assert f"argument {option}: expected an integer >= 0, got '-1'" in capsys.readouterr().err


def _cli_console_scripts():
    """Return ``(script, entry function name)`` of setup.py's console scripts into ``cli``."""
    setup = (Path(__file__).resolve().parents[1] / 'setup.py').read_text()
    return re.findall(r"'(\w+) = finger_synth\.cli:(\w+)'", setup)


@pytest.mark.parametrize('script, entry', _cli_console_scripts())
def test_a_console_script_names_itself_in_its_usage(monkeypatch, capsys, script, entry):
    monkeypatch.setattr(sys, 'argv', [script, '--no-such-option'])
    with pytest.raises(SystemExit) as stopped:
        getattr(cli, entry)()
    err = capsys.readouterr().err
    assert stopped.value.code == 2
    assert err.startswith(f'usage: {script} [-h]'), err
    assert f'\n{script}: error: ' in err, err
    assert 'python -m finger_synth' not in err


def test_the_module_command_keeps_its_usage(capsys):
    with pytest.raises(SystemExit):
        cli.main(['rviz-config', '--body-id', '-1'])
    err = capsys.readouterr().err
    assert err.startswith('usage: python -m finger_synth rviz-config [-h]'), err
    assert '\npython -m finger_synth rviz-config: error: argument --body-id' in err, err
