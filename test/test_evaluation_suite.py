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

"""The multi-corpus evaluation: planning, the table, the files, and a reduced run end to end."""

import json

from finger_synth import cli
from finger_synth.corpus.generator import generate_take, TakeSpec
from finger_synth.evaluation import suite
from finger_synth.motion.bvh_writer import write_bvh
import pytest


def _report(rate, rmse):
    return {'method': 'finger_synth', 'estimation_rate': rate, 'finger_rmse_deg': rmse,
            'jerk_ratio': 1.5, 'per_take': [{'take': 'a', 'gestures': 3}],
            'baselines': {'mean_pose': {'estimation_rate': None, 'finger_rmse_deg': 12.0}}}


def test_worst_case_takes_each_metric_at_its_worst_entry():
    second = _report(0.95, 7.5)
    second['jerk_ratio'] = 0.2  # further from 1 by ratio than 1.5
    second['lag_frames'] = -3.0  # further from 0 than 2
    first = dict(_report(0.8, 6.0), lag_frames=2.0)
    real = dict(_report(None, 30.0), lag_frames=0.0)
    document = {'entries': [
        {'name': 'a', 'kind': 'synthetic', 'methods': suite.method_figures(first)},
        {'name': 'b', 'kind': 'synthetic', 'methods': suite.method_figures(second)},
        {'name': 'r', 'kind': 'real', 'methods': suite.method_figures(real)},
        {'name': 'c', 'kind': 'real', 'skipped': 'why'}]}
    worst = suite.worst_case(document, 'synthetic')
    assert worst['finger_synth']['estimation_rate'] == 0.8
    assert worst['finger_synth']['finger_rmse_deg'] == 7.5
    assert worst['finger_synth']['jerk_ratio'] == 0.2
    assert worst['finger_synth']['lag_frames'] == -3.0
    assert worst['mean_pose']['estimation_rate'] is None
    assert suite.worst_case(document)['finger_synth']['finger_rmse_deg'] == 30.0
    # Worst rows per kind with two evaluated entries of it: synthetic here, not real.
    last = suite.format_table(document).splitlines()[-2:]
    assert [line.split()[:3] for line in last] == [['worst', 'synthetic', 'finger_synth'],
                                                   ['worst', 'synthetic', 'mean_pose']]


def test_plan_lists_every_corpus_then_every_real_take(tmp_path):
    real = tmp_path / 'real'
    real.mkdir()
    for name in ('b.bvh', 'a.bvh'):
        (real / name).write_text('HIERARCHY\n')
    corpora = suite.default_corpora()
    assert [c.name for c in corpora] == ['joerg-seed0', 'joerg-seed1', 'solo-seed0',
                                         'solo-seed1']
    entries = suite.plan(tmp_path / 'work', corpora, real, real_blocks=3)
    assert [(e.name, e.kind, e.protocol) for e in entries[-2:]] == [
        ('a', 'real', 'blocks:3'), ('b', 'real', 'blocks:3')]
    assert all(e.protocol == 'loo' and e.data == tmp_path / 'work' / e.name
               for e in entries[:4])
    with pytest.raises(ValueError, match='no BVH'):
        suite.plan(tmp_path, corpora, tmp_path / 'work')


def test_table_and_files_hold_every_entry_skipped_ones_with_their_reason(tmp_path):
    document = {'entries': [
        {'name': 'joerg-seed0', 'protocol': 'loo', 'methods': suite.method_figures(
            _report(0.875, 6.1))},
        {'name': 'zeggs', 'protocol': 'blocks:4', 'skipped': 'no blocks protocol'}]}
    table = suite.format_table(document).splitlines()
    assert table[0].split() == ['corpus', 'method', 'rate', 'rmse_deg', 'jerk']
    assert table[1].split() == ['joerg-seed0', 'finger_synth', '87.5', '%', '6.10', '1.5']
    assert table[2].split() == ['joerg-seed0', 'mean_pose', '-', '12.00', '-']
    assert table[3].split()[:2] == ['zeggs', 'skipped:'] and 'no blocks' in table[3]
    assert len(table) == 4  # one evaluated entry: no worst-case rows
    written = suite.write_suite(document, tmp_path / 'out')
    assert [p.name for p in written] == ['SUITE.json', 'suite.txt', 'suite.png']
    assert json.loads(written[0].read_text())['entries'][1]['skipped'] == 'no blocks protocol'
    assert written[2].read_bytes()[:4] == b'\x89PNG'


def test_reduced_suite_generates_evaluates_and_reports_each_corpus(tmp_path, capsys):
    # A short unlabelled take stands in for real capture: evaluated with blocks:K where the
    # evaluate command has that protocol, reported as skipped (with the reason) where not.
    motion, _, _ = generate_take(TakeSpec('real', 'single', 0, gesture='stop'), fps=30.0)
    (tmp_path / 'real').mkdir()
    write_bvh(motion, tmp_path / 'real' / 'take.bvh')
    out = tmp_path / 'suite'
    assert cli.main(['evaluate-suite', '--out', str(out), '--reduced', '--seeds', '0',
                     '--no-baselines', '--real-mocap', str(tmp_path / 'real')]) == 0
    captured = capsys.readouterr()
    assert 'evaluate-suite: [1/3] joerg-seed0: generating' in captured.err
    document = json.loads((out / 'SUITE.json').read_text())
    rows = {row['name']: row for row in document['entries']}
    assert list(rows) == ['joerg-seed0', 'solo-seed0', 'take']
    for name, style in (('joerg-seed0', 'joerg'), ('solo-seed0', 'solo')):
        row = rows[name]
        assert row['style'] == style and row['protocol'] == 'loo' and row['gestures'] > 0
        assert list(row['methods']) == ['finger_synth', 'finger_synth_unsmoothed', 'paper']
        for figures in row['methods'].values():
            assert 0.0 <= figures['estimation_rate'] <= 1.0
            assert figures['finger_rmse_deg'] > 0.0
        assert (out / name / 'labels.csv').is_file() and (out / 'reports' / f'{name}.json')
    # Every held-out solo gesture has another take of its class in training: some are read.
    assert rows['solo-seed0']['methods']['finger_synth']['estimation_rate'] > 0.0
    assert rows['take']['protocol'] == 'blocks:4'
    assert 'skipped' in rows['take'] or rows['take']['methods']['finger_synth']
    for name in rows:
        assert name in captured.out
    assert (out / 'suite.png').is_file()


def test_bad_suite_options_exit_2(tmp_path, capsys):
    assert cli.main(['evaluate-suite', '--out', str(tmp_path), '--styles', 'joerg,x']) == 2
    assert 'unknown x' in capsys.readouterr().err
    assert cli.main(['evaluate-suite', '--out', str(tmp_path), '--seeds', 'a']) == 2
    assert '--seeds' in capsys.readouterr().err


def test_reduced_help_counts_the_takes_reduced_corpora_makes():
    counts = {c.style: len(c.takes) for c in suite.reduced_corpora(('joerg', 'solo'), (0,))}
    subparsers = next(a for a in cli.build_parser()._actions if a.dest == 'command')
    text = ' '.join(subparsers.choices['evaluate-suite'].format_help().split())
    assert f"{counts['joerg']} joerg takes, {counts['solo']} solo takes" in text, text


def test_negligible_figures_print_as_evaluate_prints_them():
    from finger_synth.evaluation import report
    mean_pose = {'method': 'mean_pose', 'estimation_rate': None, 'finger_rmse_deg': 12.0,
                 'jerk_ratio': 3.78e-28, 'baselines': {}}
    document = {'entries': [{'name': 'joerg-seed0', 'protocol': 'loo',
                             'methods': suite.method_figures(mean_pose)}]}
    row = suite.format_table(document).splitlines()[1].split()
    assert row == ['joerg-seed0', 'mean_pose', '12.00', '~0']  # no rate: no rate column
    assert report.format_rate_table(mean_pose).splitlines()[1].split()[-1] == '~0'
