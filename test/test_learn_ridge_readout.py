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

"""The ridge read-out: its fit, its storage with the model and its blend into the output."""

from finger_synth.evaluation.synthetic import make_synthetic_chains
from finger_synth.learn import ridge_readout, training, training_params
from finger_synth.learn.estimator import FingerEstimator
from finger_synth.learn.features import hand_features, HandFeatureSpec
from finger_synth.learn.hhmm import HierarchicalHMM
from finger_synth.learn.model_file import load_model, save_model
from finger_synth.learn.readout import CriticalFollower
from finger_synth.learn.readout_defaults import READOUT, usable_readout
from finger_synth.sensor.simulator import SensorNoise
import numpy as np
import pytest
from test_learn_training import write_corpus

N_HAND, N_FINGER = 4, 3


def _hhmm():
    chains = make_synthetic_chains(8, 6, N_HAND, N_FINGER, samples_per_state=4, seed=0)
    return HierarchicalHMM(N_HAND, reg_rel=0.2).fit(chains)


def test_fit_ridge_recovers_a_linear_map_and_ignores_constant_columns():
    rng = np.random.default_rng(0)
    features = rng.normal(size=(500, 3)) * [1.0, 5.0, 0.0] + [0.0, 2.0, 7.0]
    gain = np.array([[0.5, -0.1, 0.0], [0.0, 0.3, 0.0]])
    fingers = features @ gain.T + [0.2, -0.4]
    fitted, offset = ridge_readout.fit_ridge(features, fingers, 0.0)
    np.testing.assert_allclose(fitted, gain, atol=1e-9)
    np.testing.assert_allclose(offset + fitted @ features[0], fingers[0], atol=1e-9)
    shrunk, _ = ridge_readout.fit_ridge(features, fingers, 1.0)
    # A penalty equal to a feature's whole variance halves a standardised gain.
    np.testing.assert_allclose(shrunk[:, :2], gain[:, :2] / 2, atol=0.02)
    with pytest.raises(ValueError, match='ridge must be >= 0'):
        ridge_readout.fit_ridge(features, fingers, -1.0)
    with pytest.raises(ValueError, match='same N'):
        ridge_readout.fit_ridge(features, fingers[:10], 0.0)


def test_noise_in_the_regressors_shrinks_the_gain_of_a_feature_that_hardly_moves():
    # The idle-arm case: a feature moves by 1 % of the sensor's jitter in training. Fitted on
    # its clean values its gain is huge; fitted on the values with the jitter, it is small.
    rng = np.random.default_rng(1)
    clean = rng.normal(size=(2000, 1)) * 0.001
    fingers = clean * 100.0
    noisy = clean + rng.normal(size=clean.shape) * 0.1
    clean_gain, _ = ridge_readout.fit_ridge(clean, fingers, 0.01)
    noisy_gain, _ = ridge_readout.fit_ridge(noisy, fingers, 0.01)
    assert abs(clean_gain[0, 0]) > 90.0
    assert abs(noisy_gain[0, 0]) < 0.1


def test_the_blend_mixes_the_followed_ridge_into_the_output_and_holds_on_a_gap():
    model = _hhmm()
    rng = np.random.default_rng(2)
    gain = rng.normal(size=(N_FINGER, N_HAND))
    offset = rng.normal(size=N_FINGER)
    model.set_readout(gain, offset)
    plain = FingerEstimator(model, output='submodel', regression=False)
    blended = FingerEstimator(model, output='submodel', regression=False, readout_blend=0.25)
    follower = CriticalFollower(ridge_readout.RIDGE_FOLLOW_TIME, 1.0)
    frames = np.asarray(model.means_[::3, :N_HAND]) + rng.normal(0, 0.05, (len(
        model.means_[::3]), N_HAND))
    for h in frames:
        ridge = follower.update(offset + gain @ h)
        expected = 0.75 * plain.filter(h).fingers + 0.25 * ridge
        np.testing.assert_allclose(blended.filter(h).fingers, expected, atol=1e-12)
    held = blended.filter(np.full(N_HAND, np.nan))
    assert not held.valid
    np.testing.assert_allclose(held.fingers, 0.75 * plain.filter(np.full(N_HAND, np.nan))
                               .fingers + 0.25 * follower.hold(), atol=1e-12)


def test_a_model_without_a_ridge_runs_the_shipped_read_out_with_blend_zero():
    model = _hhmm()
    options, note = usable_readout(model, READOUT)
    assert options == dict(READOUT, readout_blend=0.0) and 'readout_ridge' in note
    FingerEstimator(model, **options)  # runs, where the blend itself is refused (below)
    model.set_readout(np.zeros((N_FINGER, N_HAND)), np.zeros(N_FINGER), 0.3)
    assert usable_readout(model, READOUT) == (READOUT, None)


def test_blend_options_are_checked():
    model = _hhmm()
    with pytest.raises(ValueError, match='readout_ridge'):
        FingerEstimator(model, readout_blend=0.5)
    model.set_readout(np.zeros((N_FINGER, N_HAND)), np.zeros(N_FINGER))
    with pytest.raises(ValueError, match='readout_blend must be in'):
        FingerEstimator(model, readout_blend=1.5)
    with pytest.raises(ValueError, match='readout_follow_time'):
        ridge_readout.RidgeBlend(model.readout_gain_, model.readout_offset_, 0.5, -1.0)
    with pytest.raises(ValueError, match='readout: expected gain'):
        model.set_readout(np.zeros((N_HAND, N_FINGER)), np.zeros(N_FINGER))
    with pytest.raises(training_params.TrainingParamError, match='readout_ridge'):
        training_params.TrainingParams(readout_ridge=-0.1)


@pytest.fixture(scope='module')
def takes(tmp_path_factory):
    return training.load_takes([write_corpus(tmp_path_factory.mktemp('ridge') / 'data',
                                             n_takes=2, seed=3)])


def test_training_fits_the_read_out_under_sensor_noise_and_the_model_file_keeps_it(
        takes, tmp_path):
    model = training.train_takes(takes, hands='right',
                                 params={'readout_ridge': 0.1, 'max_clusters': 4})
    hhmm = model.hands['right']
    spec = HandFeatureSpec.from_dict(model.feature_spec)
    assert hhmm.readout_gain_.shape == (hhmm.n_finger_features_, spec.n_features)
    expected = ridge_readout.fit_ridge(
        *ridge_readout.sensor_rows(takes, ('right',), spec, seed=0, noise=SensorNoise())['right'],
        0.1)
    np.testing.assert_allclose(hhmm.readout_gain_, expected[0])
    np.testing.assert_allclose(hhmm.readout_offset_, expected[1])
    # The read-out alone beats the mean pose on a training take (the fingers are a function
    # of the arm in this corpus).
    take = takes[0]
    features = hand_features(take.skeleton, 'right', spec)
    ridge = hhmm.readout_offset_ + features @ hhmm.readout_gain_.T
    truth = take.fingers['right']
    mean = np.concatenate([t.fingers['right'] for t in takes]).mean(axis=0)
    assert np.sqrt(np.mean((ridge - truth) ** 2)) < 0.8 * np.sqrt(np.mean((mean - truth) ** 2))
    path = tmp_path / 'model.npz'
    save_model(model, path)
    loaded = load_model(path).hands['right']
    np.testing.assert_array_equal(loaded.readout_gain_, hhmm.readout_gain_)
    np.testing.assert_array_equal(loaded.readout_offset_, hhmm.readout_offset_)
    out = loaded.readout_offset_ + loaded.readout_gain_ @ features[0]
    np.testing.assert_allclose(
        model.estimator('right', readout_blend=1.0).filter(features[0]).fingers, out)
    without = training.train_takes(takes, hands='right',
                                   params={'max_clusters': 4, 'readout_ridge': None})
    assert without.hands['right'].readout_gain_ is None
    assert 'readout_gain' not in without.hands['right'].to_arrays()
