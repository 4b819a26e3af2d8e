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

"""The ridge share learned by cross-validation in training, and how it is read out."""

import dataclasses

from finger_synth.evaluation.synthetic import make_synthetic_chains
from finger_synth.learn import readout_share, training, training_params
from finger_synth.learn.estimator import FingerEstimator
from finger_synth.learn.features import hand_features, HandFeatureSpec
from finger_synth.learn.hhmm import HierarchicalHMM
from finger_synth.learn.model_file import load_model, ModelFileError, save_model
from finger_synth.learn.readout_defaults import READOUT, usable_readout
from finger_synth.learn.ridge_readout import (LEARNED_BLEND, RIDGE_FOLLOW_TIME, RidgeBlend,
                                              UNLEARNED_BLEND)
from finger_synth.learn.take_folds import GUARD_SECONDS
from finger_synth.sensor.simulator import SensorNoise, SimulatedSensor
import numpy as np
import pytest
from test_learn_training import write_corpus

N_HAND, N_FINGER = 4, 3


def test_best_share_is_the_least_squares_mixture_clipped_to_the_unit_interval():
    rng = np.random.default_rng(0)
    hhmm, ridge = rng.normal(size=(2, 400, 5))
    truth = 0.7 * hhmm + 0.3 * ridge
    assert readout_share.best_share(hhmm, ridge, truth) == pytest.approx(0.3, abs=1e-12)
    noisy = truth + rng.normal(0, 0.01, truth.shape)
    assert readout_share.best_share(hhmm, ridge, noisy) == pytest.approx(0.3, abs=0.01)
    assert readout_share.best_share(hhmm, ridge, 2.0 * ridge - hhmm) == 1.0
    assert readout_share.best_share(hhmm, ridge, 2.0 * hhmm - ridge) == 0.0
    # Rows with a non-finite value are left out, not propagated.
    holed = truth.copy()
    holed[:50, 2] = np.nan
    assert readout_share.best_share(hhmm, ridge, holed) == pytest.approx(0.3, abs=1e-12)
    assert readout_share.best_share(hhmm, hhmm, truth) is None


@pytest.fixture(scope='module')
def takes(tmp_path_factory):
    return training.load_takes([write_corpus(tmp_path_factory.mktemp('share') / 'data',
                                             n_takes=3, seed=4)])


def test_folds_are_takes_when_there_are_enough_and_guarded_blocks_of_a_single_take(takes):
    pieces, folds = readout_share.share_folds(takes, 3, seed=0)
    assert pieces == takes and sorted(i for _, held in folds for i in held) == [0, 1, 2]
    pieces, folds = readout_share.share_folds(takes[:1], 3, seed=0)
    assert len(folds) == 3
    guard = int(round(GUARD_SECONDS * takes[0].skeleton.rate))
    for train, (held,) in folds:
        # No training piece reaches into the guard around the held-out block.
        assert sum(len(pieces[i]) for i in train) + len(pieces[held]) <= \
            len(takes[0]) - guard
    short = dataclasses.replace(takes[0], skeleton=takes[0].skeleton.subset(slice(0, 150)),
                                fingers={s: a[:150] for s, a in takes[0].fingers.items()},
                                labels=list(takes[0].labels[:150]))
    assert readout_share.share_folds([short], 3)[1] == []
    # Above the cap, a subset of the takes; one take longer than the cap is cut to it, so a
    # long take costs no more than many short ones.
    pieces, folds = readout_share.share_folds(takes, 2, seed=0, max_frames=250)
    assert len({piece.name.split('@')[0] for piece in pieces}) == 1 and len(folds) == 2
    assert sum(len(pieces[i]) for _, held in folds for i in held) == 250


def test_training_learns_a_share_per_hand_that_the_model_file_keeps(takes, tmp_path):
    params = {'max_clusters': 4}
    model = training.train_takes(takes, hands='both', params=params)
    shares = model.metadata['summary']['readout_share']
    assert set(shares) == {'left', 'right'}
    for side, hhmm in model.hands.items():
        assert 0.0 <= hhmm.readout_share_ <= 1.0 and hhmm.readout_share_ == shares[side]
    # The share is what the inner folds' streams ask for, fold by fold as training runs them.
    inner = dataclasses.replace(training_params.TrainingParams.from_dict(params),
                                readout_share_folds=0)
    rows = {side: ([], [], []) for side in model.hands}
    pieces, folds = readout_share.share_folds(takes, 3, seed=0, max_frames=18000)
    for train, held in folds:
        fold_model = training.train_takes([pieces[i] for i in train], 'both', inner)
        for i in held:
            for side in rows:
                for kept, part in zip(rows[side], readout_share.held_out_streams(
                        fold_model, [pieces[i]], side,
                        [readout_share.SENSOR_SEED_OFFSET + i])[0]):
                    kept.append(part)
    for side, parts in rows.items():
        expected = readout_share.best_share(*(np.concatenate(p) for p in parts))
        assert model.hands[side].readout_share_ == pytest.approx(expected, abs=1e-12)
    path = tmp_path / 'model.npz'
    save_model(model, path)
    loaded = load_model(path)
    assert {s: h.readout_share_ for s, h in loaded.hands.items()} == shares
    without = training.train_takes(takes, hands='right',
                                   params={'max_clusters': 4, 'readout_share_folds': 0})
    assert without.hands['right'].readout_share_ is None
    assert 'readout_share' not in without.hands['right'].to_arrays()


def test_held_out_takes_streamed_in_lockstep_give_each_takes_own_streams(takes):
    # Takes of different lengths (the shorter ones leave the lockstep early), with the sensor's
    # dropped frames (held outputs): each take's streams are those it gives alone.
    model = training.train_takes(takes[:2], hands='right',
                                 params={'max_clusters': 4, 'readout_share_folds': 0})
    short = dataclasses.replace(takes[1], skeleton=takes[1].skeleton.subset(slice(0, 200)),
                                fingers={s: a[:200] for s, a in takes[1].fingers.items()},
                                labels=list(takes[1].labels[:200]))
    held = [takes[2], short, takes[0]]
    together = readout_share.held_out_streams(model, held, 'right', [5, 6, 7])
    spec = HandFeatureSpec.from_dict(model.feature_spec)
    hhmm = model.hands['right']
    held_frames = 0
    for take, seed, streams in zip(held, [5, 6, 7], together):
        # Frame by frame, as the estimator and the blend run alone.
        sensor = SimulatedSensor(SensorNoise(), seed).apply(take.skeleton)
        estimator = model.estimator('right', **dict(READOUT, readout_blend=0.0))
        blend = RidgeBlend(hhmm.readout_gain_, hhmm.readout_offset_, 1.0, RIDGE_FOLLOW_TIME)
        outputs, ridges = [], []
        for h in hand_features(sensor, 'right', spec):
            out = estimator.filter(h)
            outputs.append(out.fingers)
            ridges.append(blend.mix(h, out.fingers) if out.valid else blend.hold(out.fingers))
            held_frames += not out.valid
        delivered = np.searchsorted(take.skeleton.times, sensor.times)
        for mine, theirs in zip(streams, (outputs, ridges, take.fingers['right'][delivered])):
            np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-12)
    assert len(together[1][0]) < len(together[0][0]) and held_frames > 0


def test_the_learned_blend_reads_out_the_models_share_exactly(takes):
    model = training.train_takes(takes[:2], hands='right', params={'max_clusters': 4})
    hhmm = model.hands['right']
    spec = HandFeatureSpec.from_dict(model.feature_spec)
    frames = hand_features(takes[2].skeleton, 'right', spec)[:120]
    learned = model.estimator('right', **READOUT)
    fixed = model.estimator('right', **dict(READOUT, readout_blend=hhmm.readout_share_))
    for h in frames:
        np.testing.assert_array_equal(learned.filter(h).fingers, fixed.filter(h).fingers)
    assert READOUT['readout_blend'] == LEARNED_BLEND
    assert usable_readout(hhmm, READOUT) == (READOUT, None)


def _hhmm():
    chains = make_synthetic_chains(8, 6, N_HAND, N_FINGER, samples_per_state=4, seed=0)
    return HierarchicalHMM(N_HAND, reg_rel=0.2).fit(chains)


def test_a_read_out_without_a_learned_share_runs_the_old_fixed_share_and_says_so():
    model = _hhmm()
    model.set_readout(np.zeros((N_FINGER, N_HAND)), np.zeros(N_FINGER))
    options, note = usable_readout(model, READOUT)
    assert options['readout_blend'] == UNLEARNED_BLEND and 'learned ridge share' in note
    assert FingerEstimator(model, readout_blend=LEARNED_BLEND)._ridge.blend == UNLEARNED_BLEND
    model.set_readout(np.zeros((N_FINGER, N_HAND)), np.zeros(N_FINGER), 0.25)
    assert FingerEstimator(model, readout_blend=LEARNED_BLEND)._ridge.blend == 0.25
    assert usable_readout(model, READOUT) == (READOUT, None)
    with pytest.raises(ValueError, match=r'readout_blend must be in \[0, 1\] or -1'):
        FingerEstimator(model, readout_blend=-0.5)
    with pytest.raises(ValueError, match='share must be in'):
        model.set_readout(np.zeros((N_FINGER, N_HAND)), np.zeros(N_FINGER), 1.5)


def test_share_settings_and_a_bad_stored_share_are_refused_by_name(takes, tmp_path):
    for field, value in (('readout_share_folds', 1), ('readout_share_folds', 2.5),
                         ('readout_share_frames', 0)):
        with pytest.raises(training_params.TrainingParamError, match=field):
            training_params.TrainingParams(**{field: value})
    model = training.train_takes(takes[:2], hands='right', params={'max_clusters': 4})
    path = tmp_path / 'model.npz'
    save_model(model, path)
    with np.load(path) as archive:
        members = {name: archive[name] for name in archive.files}
    members['right.readout_share'] = np.array(1.5)
    np.savez(tmp_path / 'bad.npz', **members)
    with pytest.raises(ModelFileError, match='readout_share'):
        load_model(tmp_path / 'bad.npz')


def test_two_processes_learn_the_same_shares_as_one(takes):
    from functools import partial
    inner = training_params.TrainingParams(max_clusters=4, readout_share_folds=0)
    train = partial(training.train_takes, hands='both', params=inner)
    alone = readout_share.fit_readout_share(takes, ('left', 'right'), train, workers=1)
    pooled = readout_share.fit_readout_share(takes, ('left', 'right'), train, workers=2)
    assert pooled == alone and all(0.0 <= share <= 1.0 for share in alone.values())
