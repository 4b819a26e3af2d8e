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

"""The cross-validation protocol on a tiny generated corpus (3 takes, reduced folds)."""

import csv
import json

from finger_synth.cli import main
from finger_synth.corpus.generator import default_takes
from finger_synth.corpus.generator import generate_corpus
from finger_synth.evaluation import methods as methods_module
from finger_synth.evaluation import protocol
from finger_synth.evaluation import tuning
from finger_synth.learn import take_folds
from finger_synth.learn.takes import load_takes
from finger_synth.learn.training import train_takes
from finger_synth.sensor.simulator import SensorNoise
import numpy as np
import pytest

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def corpus(tmp_path_factory):
    folder = tmp_path_factory.mktemp('corpus')
    generate_corpus(folder, seed=3, progress=False, takes=default_takes(3, 0))
    # Keep only labelled rows: rest stretches are simply unlabelled frames.
    path = folder / 'labels.csv'
    with open(path, newline='') as stream:
        rows = list(csv.reader(stream))
    with open(path, 'w', newline='') as stream:
        csv.writer(stream).writerows([rows[0]] + [r for r in rows[1:] if r[1]])
    return folder, load_takes([folder])


def _check_figures(figures, with_classes, n_classes):
    if with_classes:
        assert 0.0 <= figures['estimation_rate'] <= 1.0
        confusion = np.array(figures['confusion'])
        assert confusion.shape == (n_classes, n_classes)
        np.testing.assert_allclose(confusion.sum(axis=1) + figures['unassigned'], 1.0)
    else:
        assert figures['estimation_rate'] is None
    assert 0.0 < figures['finger_rmse_deg'] <= figures['finger_p95_deg'] * 2
    assert figures['jerk_ratio'] > 0


def test_two_folds_on_a_clean_sensor(corpus):
    _, takes = corpus
    methods = methods_module.default_methods()
    folds = take_folds.leave_one_out(len(takes))[:2]
    outputs = {}
    report = protocol.evaluate(takes, methods, folds, hands='right',
                               noise=SensorNoise.none(), progress=False, keep_outputs=outputs)
    json.dumps(report)
    classes = report['classes']
    assert len(classes) == 8
    _check_figures(report, True, 8)
    for name, figures in report['baselines'].items():
        _check_figures(figures, name != 'mean_pose', 8)
    assert [row['take'] for row in report['per_take']] == [takes[0].name, takes[1].name]
    assert sum(row['gestures'] for row in report['per_take']) == 16
    # On a clean sensor the features determine the fingers: per-frame nearest neighbour
    # must beat a constant pose by far, and the offline segment search must beat it too.
    mean = report['baselines']['mean_pose']['finger_rmse_deg']
    assert report['baselines']['nearest_neighbour']['finger_rmse_deg'] < 0.6 * mean
    assert report['baselines']['segment_search']['finger_rmse_deg'] < mean
    assert report['baselines']['nearest_neighbour']['estimation_rate'] > 0.5
    truth = outputs[(takes[0].name, 'right')]['_truth']
    assert outputs[(takes[0].name, 'right')]['finger_synth'].shape == truth.shape


def test_held_out_take_is_degraded_but_aligned(corpus):
    _, takes = corpus
    held = protocol.HeldOutTake(takes[0], seed=5)
    again = protocol.HeldOutTake(takes[0], seed=5)
    np.testing.assert_array_equal(held.frame_index, again.frame_index)
    assert len(held.frame_index) <= len(takes[0])
    np.testing.assert_allclose(takes[0].skeleton.times[held.frame_index], held.sensor.times)
    assert np.isnan(held.sensor.positions).any() or len(held.frame_index) < len(takes[0])


def test_the_idle_hand_of_a_one_handed_gesture_is_barely_engaged(corpus):
    _, takes = corpus
    held = protocol.HeldOutTake(takes[0], seed=5)
    rest = protocol.fitted_spec(takes[1:], protocol.TrainingParams())[0].rest_wrist
    left, right = held.engagement('left', rest), held.engagement('right', rest)
    assert left.shape == right.shape == held.frame_index.shape
    one_handed = {'attention', 'small', 'turn', 'wipe'}
    for gesture in held.gestures:
        inside = (held.frame_index >= gesture.start) & (held.frame_index < gesture.end)
        share = left[inside].sum() / right[inside].sum()
        if gesture.label in one_handed:
            assert share < 0.2, gesture
        elif gesture.label == 'large':
            assert share > 0.5, gesture
    outside = np.ones(len(held.frame_index), bool)
    for gesture in held.gestures:
        outside &= ~((held.frame_index >= gesture.start) & (held.frame_index < gesture.end))
    assert np.all(left[outside] == 0) and np.all(right[outside] == 0)
    with pytest.raises(ValueError, match='hand_votes'):
        protocol.evaluate(takes, [], [], hand_votes='loudest', progress=False)


def test_tuner_sees_only_training_takes(corpus):
    _, takes = corpus
    seen = []

    class Spy(tuning.GridTuner):
        def __call__(self, training_takes, hands):
            seen.append(sorted(t.name for t in training_takes))
            return super().__call__(training_takes, hands)

    lines = []
    tuner = Spy([{}], tuning.expand_grid({'smoothing': [0.0, 4.0]}), inner_folds=2,
                progress=lines.append)
    method = methods_module.HHMMMethod('finger_synth', tuner=tuner)
    protocol.evaluate(takes, [method], take_folds.leave_one_out(len(takes))[:1],
                      hands='right', progress=False)
    assert seen == [sorted(t.name for t in takes[1:])]
    chosen = method.fold_settings[0]
    assert chosen['estimator']['smoothing'] in (0.0, 4.0)
    # The progress line labels both choices, as the report's fold settings key them.
    assert lines == [f'tuning chose training {{}} (defaults), estimator {{"smoothing": '
                     f'{chosen["estimator"]["smoothing"]}}} (inner rate '
                     f'{chosen["tuning"]["inner_rate"]:.3f}, rmse '
                     f'{chosen["tuning"]["inner_rmse_deg"]:.2f} deg, jerk '
                     f'{chosen["tuning"]["inner_jerk_ratio"]:.3g})'], lines
    assert chosen['tuning']['candidates'] == 2
    # The share the fold's model learned is in the report, for the hand it was trained on.
    assert set(chosen['readout_share']) == {'right'}
    assert 0.0 <= chosen['readout_share']['right'] <= 1.0


def test_transition_swap_keeps_gaussians(corpus):
    _, takes = corpus
    model = train_takes(takes[:2], 'right')
    swapped = tuning.with_transitions(model, {'exit_probability': 0.9})
    before, after = model.hands['right'], swapped.hands['right']
    np.testing.assert_array_equal(before.means_, after.means_)
    assert after.exit_probability == 0.9 and before.exit_probability != 0.9
    assert not np.allclose(before.dense_transmat(), after.dense_transmat())


def test_evaluate_command_writes_report_and_plots(corpus, tmp_path):
    folder, _ = corpus
    report = tmp_path / 'REPORT.json'
    code = main(['evaluate', str(folder), '--protocol', 'kfold:2', '--report', str(report),
                 '--plots', str(tmp_path / 'plots'), '--hands', 'right', '--tune', 'none',
                 '--quiet'])
    assert code == 0
    data = json.loads(report.read_text())
    for key in ('estimation_rate', 'classes', 'confusion', 'finger_rmse_deg',
                'finger_p95_deg', 'jerk_ratio', 'per_take', 'baselines'):
        assert key in data
    assert data['hand_votes'] == 'engagement' and 'engagement' in data['decision_rule']
    assert set(data['baselines']) == {'finger_synth_unsmoothed', 'paper', 'mean_pose',
                                      'nearest_neighbour', 'segment_search'}
    for name in ('confusion.png', 'error_over_time.png', 'gesture_angles.png'):
        assert (tmp_path / 'plots' / name).stat().st_size > 10000
    with pytest.raises(SystemExit) as refused:  # argparse's usage error, before any loading
        main(['evaluate', str(folder), '--protocol', 'bogus', '--report', str(report),
              '--quiet'])
    assert refused.value.code == 2


def test_blocks_hold_out_one_block_and_train_clear_of_its_guard(corpus):
    _, takes = corpus
    pieces, folds, sources = take_folds.take_blocks(takes, 3)
    assert len(folds) == 3 * len(takes)
    by_name = {piece.name: piece for piece in pieces}
    covered = {take.name: [] for take in takes}
    for train, (held,) in folds:
        block = pieces[held]
        source = sources[block.name]
        covered[source].append(block.skeleton.times)
        assert held not in train
        for i in train:
            piece = pieces[i]
            assert piece.name.startswith(source + '@')
            gap = np.abs(piece.skeleton.times[:, None] - block.skeleton.times[None]).min()
            assert gap >= take_folds.GUARD_SECONDS - 1e-9
        assert len(by_name[block.name].fingers['right']) == len(block.labels)
    for take in takes:
        times = np.concatenate(covered[take.name])
        np.testing.assert_array_equal(times, take.skeleton.times)
    with pytest.raises(ValueError, match='at least 2'):
        take_folds.take_blocks(takes, 1)
    with pytest.raises(ValueError, match=takes[0].name):
        take_folds.take_blocks(takes, len(takes[0]) // 40)


def test_blocks_report_the_ratio_to_the_fold_mean_and_how_the_output_moves(corpus):
    _, takes = corpus
    pieces, folds, sources = take_folds.take_blocks(takes[:2], 2)
    methods = [methods_module.MeanPoseMethod(), methods_module.NearestNeighbourMethod()]
    report = protocol.evaluate(pieces, methods, folds, hands='right',
                               noise=SensorNoise.none(), progress=False, source_names=sources)
    mean, nearest = report, report['baselines']['nearest_neighbour']
    assert [row['source'] for row in mean['per_take']] == [takes[0].name] * 2 + [
        takes[1].name] * 2
    assert mean['finger_rmse_ratio'] == pytest.approx(1.0)
    assert mean['finger_corr'] == 0.0 and mean['motion_ratio'] == 0.0
    assert mean['lag_frames'] is None
    # The reference of every row is the mean pose of the same fold, on the same frames.
    for ours, reference in zip(nearest['per_take'], mean['per_take']):
        assert ours['reference_rmse_deg'] == pytest.approx(reference['finger_rmse_deg'])
        assert ours['finger_rmse_ratio'] == pytest.approx(
            ours['finger_rmse_deg'] / reference['finger_rmse_deg'])
    assert nearest['motion_ratio'] > 0.3 and -1.0 <= nearest['finger_corr'] <= 1.0


def test_evaluate_command_runs_blocks_on_a_single_take(corpus, tmp_path, capsys):
    folder, takes = corpus
    single = tmp_path / 'one'
    single.mkdir()
    (single / 'take.bvh').symlink_to(folder / (takes[0].name + '.bvh'))
    report = tmp_path / 'REPORT.json'
    code = main(['evaluate', str(single), '--protocol', 'blocks:2', '--report', str(report),
                 '--hands', 'right', '--tune', 'none', '--quiet'])
    assert code == 0
    data = json.loads(report.read_text())
    assert data['protocol'] == 'blocks:2' and data['folds'] == 2
    for figures in [data] + list(data['baselines'].values()):
        for key in ('finger_rmse_ratio', 'finger_corr', 'motion_ratio', 'lag_frames'):
            assert key in figures
    assert data['baselines']['mean_pose']['finger_rmse_ratio'] == pytest.approx(1.0)
    out = capsys.readouterr().out
    assert 'vs_mean' in out and 'segment_search' in out
    with pytest.raises(SystemExit) as refused:
        main(['evaluate', str(single), '--protocol', 'blocks:1', '--report', str(report),
              '--quiet'])
    assert refused.value.code == 2
