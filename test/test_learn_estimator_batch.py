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

"""Several hands of one model in one array step: the same estimates as each hand's filter."""

from finger_synth.evaluation.synthetic import make_synthetic_chains
from finger_synth.learn.estimator import FingerEstimator
from finger_synth.learn.estimator_batch import batch_key, filter_hands
from finger_synth.learn.hhmm import HierarchicalHMM
import numpy as np
import pytest

N_HAND, N_FINGER, N_HANDS, N_FRAMES = 4, 3, 5, 120
TOLERANCE = 1e-12


def _model(gain_type='state', covariance_type='full', sort=False, seed=0):
    chains = make_synthetic_chains(12, 6, N_HAND, N_FINGER, samples_per_state=4, seed=seed)
    model = HierarchicalHMM(N_HAND, reg_rel=0.2, gain_type=gain_type,
                            covariance_type=covariance_type).fit(chains)
    rng = np.random.default_rng(seed)
    model.set_readout(rng.normal(scale=0.1, size=(N_FINGER, N_HAND)),
                      rng.normal(size=N_FINGER))
    return model.sorted_by_phase()[0] if sort else model


def _streams(model, seed=3):
    """(T, B, H) hand frames of B hands wandering among the states, with missing stretches."""
    rng = np.random.default_rng(seed)
    means = model.means_[:, :N_HAND]
    frames = np.empty((N_FRAMES, N_HANDS, N_HAND))
    for b in range(N_HANDS):
        state = rng.integers(model.n_states_)
        for t in range(N_FRAMES):
            if rng.random() < 0.15:
                state = (state + rng.integers(1, 4)) % model.n_states_
            frames[t, b] = means[state] + rng.normal(scale=0.3, size=N_HAND)
    frames[20:24, 1] = np.nan  # a short gap: predict-only steps
    frames[40:70, 2, 0] = np.inf  # longer than max_gap: the recursion restarts
    frames[90, :] = np.nan  # every hand missing at once
    frames[100, 3] = 1e200  # absurd: every emission vanishes
    return frames


def _assert_same(batched, alone):
    assert (batched.phase, batched.submodel, batched.label, batched.valid,
            batched.n_active) == (alone.phase, alone.submodel, alone.label, alone.valid,
                                  alone.n_active)
    for name in ('fingers', 'phase_posterior', 'submodel_posterior'):
        np.testing.assert_allclose(getattr(batched, name), getattr(alone, name), rtol=0,
                                   atol=TOLERANCE, err_msg=name)
    assert batched.progress == pytest.approx(alone.progress, abs=TOLERANCE)
    if alone.valid:
        assert batched.log_likelihood == pytest.approx(alone.log_likelihood, rel=TOLERANCE)
    else:
        assert np.isnan(batched.log_likelihood)


OPTIONS = [
    {},  # the paper's read-out, defaults of FingerEstimator
    {'output': 'mixture', 'regression': False, 'smoothing': 1.0, 'follow_time': 3.0,
     'follow_feedforward': 1.0, 'readout_blend': 0.4},  # the read-out shipped until 2026-12
    {'output': 'submodel', 'regression': 'pooled', 'likelihood_window': 3.0,
     'output_threshold': 0.0},
    {'output': 'likeliest', 'regression': True, 'prune_threshold': 1e-3,
     'output_threshold': 0.05, 'max_gap': 5},
    # Most predictions under the threshold in every state: the rule for a row with none
    # above it (keep the states that carry any) in both paths.
    {'output': 'mixture', 'prune_threshold': 0.9},
]


@pytest.mark.parametrize('options', OPTIONS)
@pytest.mark.parametrize('gain_type,sort', [('state', False), ('submodel', True)])
def test_one_step_of_all_hands_equals_each_hands_filter(options, gain_type, sort):
    model = _model(gain_type=gain_type, sort=sort)
    alone = [FingerEstimator(model, **options) for _ in range(N_HANDS)]
    together = [FingerEstimator(model, **options) for _ in range(N_HANDS)]
    frames = _streams(model)
    valid = invalid = 0
    for t, rows in enumerate(frames):
        if t == 60:
            alone[4].reset()  # hands need not be at the same point of their recursion
            together[4].reset()
        with np.errstate(over='ignore', invalid='ignore'):
            expected = [e.filter(h) for e, h in zip(alone, rows)]
            batched = filter_hands(together, rows)
        for b, a in zip(batched, expected):
            _assert_same(b, a)
        for a, b in zip(alone, together):
            np.testing.assert_allclose(b.posterior, a.posterior, rtol=0, atol=TOLERANCE)
        valid += sum(o.valid for o in batched)
        invalid += sum(not o.valid for o in batched)
    # Most frames took the batched path, and the missing and absurd ones their own filter.
    assert valid > 0.8 * N_FRAMES * N_HANDS and invalid >= 4 + 30 + N_HANDS + 1


def test_the_absurd_frame_is_missing_for_that_hand_only():
    model = _model()
    estimators = [FingerEstimator(model) for _ in range(3)]
    rows = np.repeat(model.means_[:1, :N_HAND], 3, axis=0)
    filter_hands(estimators, rows)
    rows[1] = 1e200
    with np.errstate(over='ignore', invalid='ignore'):
        outputs = filter_hands(estimators, rows)
    assert [o.valid for o in outputs] == [True, False, True]


def test_mixed_models_or_shapes_are_refused_before_any_hand_moves():
    model, other = _model(), _model(seed=1)
    estimators = [FingerEstimator(model), FingerEstimator(model, output='mixture')]
    rows = np.repeat(model.means_[:1, :N_HAND], 2, axis=0)
    with pytest.raises(ValueError, match='differ'):
        filter_hands(estimators, rows)
    with pytest.raises(ValueError, match='differ'):
        filter_hands([FingerEstimator(model), FingerEstimator(other)], rows)
    with pytest.raises(ValueError, match=r'hand_frames: expected shape \(2, 4\)'):
        filter_hands(estimators[:1] * 2, rows[:, :3])
    assert all(e.posterior is not None and e._alpha is None for e in estimators)
    assert batch_key(FingerEstimator(model, smoothing=5.0)) == batch_key(estimators[0])
    assert filter_hands([], np.empty((0, N_HAND))) == []


@pytest.mark.parametrize('gain_type', ['state', 'submodel'])
def test_row_kernels_equal_their_one_row_forms(gain_type):
    model = _model(gain_type=gain_type)
    rng = np.random.default_rng(5)
    alphas = rng.dirichlet(np.ones(model.n_states_), size=4)
    alphas[1, : model.n_states_ // 2] = 0.0
    np.testing.assert_allclose(model.predict_rows(alphas),
                               [model.predict_step(a) for a in alphas], rtol=1e-13, atol=1e-16)
    hands = rng.normal(size=(4, N_HAND))
    np.testing.assert_allclose(model.weighted_conditional_mean_rows(hands, alphas),
                               [model.weighted_conditional_mean(h, a)
                                for h, a in zip(hands, alphas)], rtol=1e-12, atol=1e-14)
