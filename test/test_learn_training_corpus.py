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

"""End to end on three takes of the synthetic corpus: train, then estimate a training take."""

from finger_synth.corpus.generator import default_takes, generate_corpus
from finger_synth.learn import training
from finger_synth.learn.features import hand_features, HandFeatureSpec
from finger_synth.learn.readout_defaults import READOUT
from finger_synth.sensor.simulator import SensorNoise, SimulatedSensor
import numpy as np
import pytest

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def corpus_takes(tmp_path_factory):
    # Three protocol takes (24 labelled gestures of the 8 classes) at 60 fps: resampling to
    # 30 Hz is still exercised, at half the reading cost of the default 120 fps.
    out = tmp_path_factory.mktemp('corpus')
    generate_corpus(out, seed=0, progress=False, takes=default_takes()[:3], fps=60)
    return training.load_takes([out])


@pytest.fixture(scope='module')
def corpus_model(corpus_takes):
    return training.train_takes(corpus_takes, hands='both')


def _scores(model, take, side, skeleton, mean_pose):
    """RMS finger error over the mean pose's, and the share of labelled frames named right."""
    spec = HandFeatureSpec.from_dict(model.feature_spec)
    index = np.searchsorted(take.skeleton.times, skeleton.times - 1e-9)
    out = model.estimator(side, **READOUT).filter_batch(hand_features(skeleton, side, spec))
    truth = take.fingers[side][index]
    ratio = (np.sqrt(np.mean((out.fingers - truth) ** 2))
             / np.sqrt(np.mean((mean_pose - truth) ** 2)))
    labels = np.array(take.labels)[index]
    labelled = labels != ''
    agreement = np.mean(np.array(out.label)[labelled] == labels[labelled])
    return ratio, agreement


def test_summary_counts_every_phase(corpus_model, corpus_takes):
    summary = corpus_model.metadata['summary']
    assert summary['takes'] == 3
    assert summary['frames'] == sum(len(t) for t in corpus_takes)
    for side in ('left', 'right'):
        for row in summary['hands'][side]['phases']:
            assert 1 <= row['clusters'] <= row['segments']
    assert len(summary['hands']['right']['labels']) >= 6


def test_estimates_reproduce_the_training_takes(corpus_model, corpus_takes):
    # The bounds, RMS finger error as a share of the mean pose's on the same frames (the
    # best constant output; an estimator ignoring the arm scores 1.0 or worse), and the share
    # of labelled frames whose output came from a sub-model of the right class (chance:
    # 1/8), with the shipped read-out. Measured with the training defaults of today: right
    # 0.28-0.34 and 72-77 %, left (which moves less, so its fingers vary less) 0.29-0.55;
    # through the simulated sensor, right 0.39-0.82 (one take of three trained on is little:
    # the held-out figures of the evaluation chose these defaults). The bounds leave room for
    # a retune, none for a pipeline that lost the arm.
    mean_pose = {side: np.concatenate([t.fingers[side] for t in corpus_takes]).mean(axis=0)
                 for side in ('left', 'right')}
    for k, take in enumerate(corpus_takes):
        ratio, agreement = _scores(corpus_model, take, 'right', take.skeleton,
                                   mean_pose['right'])
        assert ratio < 0.4 and agreement > 0.5, (take.name, ratio, agreement)
        ratio, _ = _scores(corpus_model, take, 'left', take.skeleton, mean_pose['left'])
        assert ratio < 0.6, (take.name, ratio)
        noisy = SimulatedSensor(SensorNoise(), seed=k).apply(take.skeleton)
        ratio, _ = _scores(corpus_model, take, 'right', noisy, mean_pose['right'])
        assert ratio < 0.9, (take.name, ratio)
