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

"""The training pipeline on a small hand-made mocap corpus: labels, parameters, end to end."""

import csv
import json

from finger_synth.corpus.generator import generate_corpus, TakeSpec
from finger_synth.learn import takes as take_loading
from finger_synth.learn import training, training_params, training_pool, training_summary
from finger_synth.learn.features import hand_features, HandFeatureSpec
from finger_synth.learn.model_file import load_model, save_model
from finger_synth.learn.segmentation import Phase
from finger_synth.motion.bvh import Motion
from finger_synth.motion.bvh_writer import write_bvh
from finger_synth.motion.reference_rig import reference_skeleton
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

# class -> (arm abduction from the side, degrees; forward swing, degrees; finger curl, rad)
CLASSES = {'wave': (40.0, 30.0, 0.2), 'point': (10.0, 70.0, 1.2), 'fist': (60.0, 10.0, 0.8)}
REST = np.array([80.0, 0.0, 0.1])


def _minimum_jerk(n):
    s = np.linspace(0.0, 1.0, n)
    return 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5


def write_take(path, gestures, seed=0, fps=120):
    """
    Write a BVH take of the reference rig: per gesture, reach, hold, return, rest.

    Both arms move alike (mirrored); the fingers of both hands curl by the class's amount
    while the arm is out. Returns the label rows (class, start_frame, end_frame).
    """
    rng = np.random.default_rng(seed)
    skeleton = reference_skeleton()
    track = []
    labels = []
    state = REST.copy()

    def move(target, seconds):
        nonlocal state
        n = int(seconds * fps)
        track.append(state + _minimum_jerk(n)[:, None] * (target - state))
        state = np.asarray(target, float)
        return n

    frame = move(REST, 0.8 + 0.3 * rng.random())
    for name in gestures:
        target = np.array(CLASSES[name]) + rng.normal(0, [4.0, 4.0, 0.05])
        start = frame
        frame += move(target, 0.7 + 0.2 * rng.random())
        frame += move(target, 0.5 + 0.2 * rng.random())
        frame += move(REST, 0.7 + 0.2 * rng.random())
        labels.append((name, start, frame - 1))
        frame += move(REST, 0.6 + 0.3 * rng.random())
    track = np.concatenate(track)
    n = len(track)
    rotations = np.tile([0.0, 0.0, 0.0, 1.0], (n, skeleton.n_joints, 1))
    for side, sign in (('Left', -1.0), ('Right', 1.0)):
        arm = Rotation.from_euler('YZ', np.stack([-sign * track[:, 1], sign * track[:, 0]], 1),
                                  degrees=True)
        rotations[:, skeleton.index(side + 'Arm')] = arm.as_quat()
        fore = Rotation.from_euler('Y', (-0.5 * sign * track[:, 1])[:, None], degrees=True)
        rotations[:, skeleton.index(side + 'ForeArm')] = fore.as_quat()
        curl = Rotation.from_euler('Z', (sign * track[:, 2])[:, None]).as_quat()
        for finger in ('Index', 'Middle', 'Ring', 'Pinky', 'Thumb'):
            for k in (1, 2, 3):
                rotations[:, skeleton.index(f'{side}Hand{finger}{k}')] = curl
    root = np.tile([0.0, 1.0, 0.0], (n, 1))
    write_bvh(Motion.from_local(skeleton, 1.0 / fps, rotations, root), path)
    return labels


def write_corpus(out, n_takes=3, seed=0):
    """Write n_takes takes (each class once, shuffled) and labels.csv into out."""
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    rows = ['file,class,start_frame,end_frame']
    for k in range(n_takes):
        name = f'take{k:02d}.bvh'
        for label, start, end in write_take(out / name, list(rng.permutation(list(CLASSES))),
                                            seed=seed + k):
            rows.append(f'{name},{label},{start},{end}')
    (out / 'labels.csv').write_text('\n'.join(rows) + '\n')
    return out


@pytest.fixture(scope='module')
def corpus(tmp_path_factory):
    return write_corpus(tmp_path_factory.mktemp('mini') / 'data', n_takes=3, seed=0)


@pytest.fixture(scope='module')
def takes(corpus):
    return training.load_takes([corpus])


@pytest.fixture(scope='module')
def model(takes):
    return training.train_takes(takes, hands='both')


def test_load_takes_resamples_projects_and_labels(takes):
    assert [t.name for t in takes] == ['take00', 'take01', 'take02']
    for take in takes:
        assert take.source_fps == pytest.approx(120.0)
        assert np.allclose(np.diff(take.skeleton.times), 1 / 30.0)
        assert take.skeleton.positions.shape == (len(take), 25, 3)
        for side in ('left', 'right'):
            assert take.fingers[side].shape == (len(take), 20)
        assert set(take.labels) == {'', 'wave', 'point', 'fist'}
        # A labelled frame is one where the arm is away from rest: fingers curled past rest.
        labelled = np.array([bool(x) for x in take.labels])
        curl = np.abs(take.fingers['right']).max(axis=1)
        assert curl[labelled].mean() > curl[~labelled].mean()


def test_training_summary_matches_the_corpus(model):
    summary = model.metadata['summary']
    assert summary['takes'] == 3
    for side in ('left', 'right'):
        hand = summary['hands'][side]
        counts = {row['phase']: row['segments'] for row in hand['phases']}
        # 3 takes x 3 gestures: each reach is P1 + P2, each return P4 + P5; holds and rests P3.
        assert counts == {'P1': 9, 'P2': 9, 'P3': 21, 'P4': 9, 'P5': 9}
        assert hand['clusters'] == len(model.hands[side].submodel_phase_)
        assert hand['states'] == model.hands[side].n_states_
        assert set(hand['labels']) <= set(CLASSES)
    table = training_summary.format_table1(summary)
    assert 'P3' in table and 'clusters' in table
    assert model.joint_names['right'][0] == 'rh_thumb_cmc_abd'
    assert set(model.metadata['classes']) == set(CLASSES)


def test_gesture_phases_carry_their_class_labels(model):
    hhmm = model.hands['right']
    moving = [label for label, phase in zip(hhmm.submodel_label_, hhmm.submodel_phase_)
              if phase in (Phase.P1, Phase.P2)]
    assert moving and all(label in CLASSES for label in moving)


def test_the_estimator_reproduces_the_fingers_of_a_training_take(model, takes):
    # The bound: on a take it was trained on, the online estimator's RMS finger error must
    # be under 40 % of the error of the best constant output (the mean pose of the training
    # frames) on the same frames. A model that ignored the arm could not do better than
    # 100 %; the synthetic fingers are a deterministic function of the arm's gesture, so a
    # working pipeline lands far below (about 20-45 % here).
    spec = HandFeatureSpec.from_dict(model.feature_spec)
    for side in ('left', 'right'):
        mean_pose = np.concatenate([t.fingers[side] for t in takes]).mean(axis=0)
        for take in takes:
            out = model.estimator(side).filter_batch(hand_features(take.skeleton, side, spec))
            truth = take.fingers[side]
            error = np.sqrt(np.mean((out.fingers - truth) ** 2))
            baseline = np.sqrt(np.mean((mean_pose - truth) ** 2))
            assert error < 0.4 * baseline, (side, take.name, error, baseline)


def test_the_model_file_round_trip_keeps_the_spec_and_summary(model, tmp_path):
    path = tmp_path / 'model.npz'
    save_model(model, path)
    loaded = load_model(path)
    assert HandFeatureSpec.from_dict(loaded.feature_spec) == \
        HandFeatureSpec.from_dict(model.feature_spec)
    assert loaded.metadata['summary']['hands']['right']['phases'] == \
        model.metadata['summary']['hands']['right']['phases']
    assert training_params.TrainingParams.from_dict(loaded.training_params) == \
        training_params.TrainingParams.from_dict(model.training_params)


def test_one_hand_and_the_paper_variant(takes):
    right = training.train_takes(takes, hands='right',
                                 params={'member_fingers': 'representative'})
    assert set(right.hands) == {'right'} and set(right.joint_names) == {'right'}
    assert right.training_params['member_fingers'] == 'representative'
    with pytest.raises(ValueError, match='hands'):
        training.train_takes(takes, hands='three')


def test_train_from_directories_records_a_data_fingerprint(corpus, tmp_path):
    model = training.train([corpus], hands='right', progress=False)
    assert len(model.fingerprint) == 64
    assert model.fingerprint == training.data_fingerprint([corpus])
    changed = tmp_path / 'changed'
    changed.mkdir()
    for item in corpus.iterdir():
        (changed / item.name).write_bytes(item.read_bytes())
    (changed / 'labels.csv').write_text((corpus / 'labels.csv').read_text() + '\n')
    assert training.data_fingerprint([changed]) != model.fingerprint


def test_training_params_validate_and_round_trip():
    params = training_params.TrainingParams(static_threshold=0.2,
                                            feature_weights={'delta_v': 0.5},
                                            hhmm={'reg_rel': 0.05})
    again = training_params.TrainingParams.from_dict(json.loads(json.dumps(params.to_dict())))
    assert again == params
    for bad in ({'min_length': 0}, {'member_fingers': 'all'}, {'feature_groups': ['x']},
                {'colour': 1}, {'hhmm': {'n_hand_features': 3}}, {'fps': -30}):
        with pytest.raises(ValueError):
            training_params.TrainingParams.from_dict(bad)


def _labels_error(tmp_path, text, corpus):
    data = tmp_path / 'bad'
    data.mkdir(exist_ok=True)
    (data / 'take00.bvh').write_bytes((corpus / 'take00.bvh').read_bytes())
    (data / 'labels.csv').write_text(text)
    with pytest.raises(training.TrainingDataError) as info:
        training.load_takes([data])
    return str(info.value)


@pytest.mark.parametrize('text, expected', [
    ('name,label\n', 'labels.csv:1: expected the header'),
    ('file,class,start_frame,end_frame\ntake00.bvh,wave,1\n', 'labels.csv:2: expected 4'),
    ('file,class,start_frame,end_frame\ntake00.bvh,wave,x,3\n',
     'labels.csv:2: start_frame: not an integer'),
    ('file,class,start_frame,end_frame\ntake00,wave,1,3\ntake00,wave,5,2\n',
     'labels.csv:3: end_frame: need 0 <= start_frame'),
    ('file,class,start_frame,end_frame\ntake00,wave,-5,20\n',
     'labels.csv:2: start_frame: need 0 <= start_frame <= end_frame, got -5, 20'),
    ('file,class,start_frame,end_frame\ntake00,,1,3\n,wave,1,3\n', 'labels.csv:3: file: empty'),
    ('file,class,start_frame,end_frame\nother.bvh,wave,1,3\n',
     "labels.csv:2: file: take 'other' is not in the directory"),
    ('file,class,start_frame,end_frame\ntake00,wave,0,100883\n',
     "labels.csv:2: end_frame: 100883 is past the end of take 'take00'"),
])
def test_bad_labels_name_the_file_line_and_field(tmp_path, corpus, text, expected):
    assert expected in _labels_error(tmp_path, text, corpus)


def test_bad_data_directories_are_refused(tmp_path, corpus):
    with pytest.raises(training.TrainingDataError, match='no .bvh files'):
        training.load_takes([tmp_path])
    with pytest.raises(training.TrainingDataError, match='missing: no such file or directory'):
        training.load_takes([tmp_path / 'missing'])
    broken = tmp_path / 'broken'
    broken.mkdir()
    (broken / 'take.bvh').write_text('HIERARCHY\nROOT Hips\n{\n')
    with pytest.raises(ValueError, match='take.bvh'):
        training.load_takes([broken])
    with pytest.raises(training.TrainingDataError, match='twice'):
        training.load_takes([corpus, corpus / 'take00.bvh'])
    # Single files of a labelled directory: their labels are found, the others ignored.
    (one,) = training.load_takes([corpus / 'take01.bvh'])
    assert one.name == 'take01' and set(one.labels) == {'', 'wave', 'point', 'fist'}


def test_frame_labels_map_source_frames_to_sensor_frames():
    times = np.arange(10) / 30.0
    labels = take_loading.frame_labels([('a', 8, 20), ('b', 24, 1000)], times, 120.0, 40)
    # Sensor frame k sits on source frame 4k.
    assert labels == ['', '', 'a', 'a', 'a', 'a', 'b', 'b', 'b', 'b']


def test_the_corpus_writer_and_the_label_reader_agree_on_inclusive_ends(tmp_path):
    # Both sides use 0-based frames with end_frame inclusive: the generator tiles a take with
    # rows where the next starts at end_frame + 1; read_label_rows and frame_labels label
    # start_frame..end_frame. At the source rate nothing is resampled, so the per-frame
    # labels must be the rows expanded, first and last frame of every row included.
    generate_corpus(tmp_path, seed=2, progress=False, fps=30.0,
                    takes=[TakeSpec('free01', 'freeform', 50, n_gestures=2)])
    with open(tmp_path / 'labels.csv', newline='') as stream:
        written = [(r['class'], int(r['start_frame']), int(r['end_frame']))
                   for r in csv.DictReader(stream)]
    assert written[0][1] == 0
    assert all(b[1] == a[2] + 1 for a, b in zip(written, written[1:]))
    rows = take_loading.read_label_rows(tmp_path / 'labels.csv')
    assert [(r.label, r.start, r.end) for r in rows] == written
    assert {r.take for r in rows} == {'free01'}
    (take,) = training.load_takes([tmp_path], fps=30.0)
    expected = [''] * (written[-1][2] + 1)
    for label, start, end in written:
        expected[start:end + 1] = [label] * (end - start + 1)
    assert take.labels == expected


def test_label_groups_keep_the_representative_and_cover_every_member():
    rng = np.random.default_rng(3)
    wrists = [np.cumsum(rng.normal(size=(12, 3)), axis=0) for _ in range(6)]
    labels = ['b', 'a', 'b', '', 'a', 'a']
    groups = training_pool.label_groups(np.array([0, 1, 2, 4, 5]), labels, 4, wrists)
    assert [sorted({labels[m] for m in g}) for _, g in groups] == [['a'], ['b']]
    (rep_a, group_a), (rep_b, group_b) = groups
    assert rep_a == 4 and list(group_a) == [1, 4, 5]
    assert rep_b in (0, 2) and list(group_b) == [0, 2]


def test_split_labels_gives_one_chain_per_cluster_and_class():
    # Two classes whose segments are alike up to noise: one cluster mixes them, split each
    # class gets its own chain, and each chain is named after its own members.
    rng = np.random.default_rng(5)
    base = np.cumsum(rng.normal(size=(14, 3)), axis=0) * 0.01
    wrists = [base + rng.normal(scale=1e-3, size=base.shape) for _ in range(8)]
    fingers = [np.full((14, 20), 0.3) + rng.normal(scale=1e-3, size=(14, 20)) for _ in range(8)]
    hands = [rng.normal(size=(14, 5)) for _ in range(8)]
    labels = ['calm', 'chop'] * 4
    params = training_params.TrainingParams(max_clusters=1, split_labels=False)
    mixed = training_pool.phase_chains(1, wrists, fingers, hands, labels, params)
    split = training_pool.phase_chains(
        1, wrists, fingers, hands, labels,
        training_params.TrainingParams(max_clusters=1, split_labels=True))
    assert [c.label for c in mixed] == ['calm']
    assert [c.label for c in split] == ['calm', 'chop']
    assert [c.cluster for c in split] == [0, 1]
    with pytest.raises(training_params.TrainingParamError, match='split_labels'):
        training_params.TrainingParams(split_labels='yes')


def test_split_labels_trains_end_to_end_with_at_least_the_unsplit_sub_models(takes, model):
    # split_labels is the default: the fixture's model is split, one trained without is not.
    assert model.training_params['split_labels'] is True
    unsplit = training.train_takes(takes, hands='right', params={'split_labels': False})
    assert unsplit.training_params['split_labels'] is False
    default = unsplit.hands['right']
    hhmm = model.hands['right']
    for phase in range(5):
        assert np.count_nonzero(hhmm.submodel_phase_ == phase) >= \
            np.count_nonzero(default.submodel_phase_ == phase)
    moving = [label for label, phase in zip(hhmm.submodel_label_, hhmm.submodel_phase_)
              if phase in (Phase.P1, Phase.P2)]
    assert moving and all(label in CLASSES for label in moving)
