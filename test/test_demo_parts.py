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

"""The demo's parts without ROS: alignment, gesture votes, stage errors, poses, renderer."""

import dataclasses
from types import SimpleNamespace

from finger_synth.corpus.generator import default_takes, generate_corpus
from finger_synth.demo.animation import AnimationData, AnimationRenderer, render_animation
from finger_synth.demo.held_out import align_outputs, build_input, HeldOutInput
from finger_synth.demo.poses import PoseBuilder
from finger_synth.demo.results import _read_out
from finger_synth.demo.stages import StageError, StageRunner
from finger_synth.learn.takes import load_takes
from finger_synth.learn.training import fitted_spec
from finger_synth.learn.training_params import TrainingParams
from finger_synth.motion.bvh import Motion
from finger_synth.motion.finger_angles import finger_angles
from finger_synth.motion.kinematics import forward_kinematics
from finger_synth.motion.mapping import resolve_mapping
from finger_synth.motion.reference_rig import reference_skeleton
import numpy as np
from PIL import Image
import pytest
from scipy.spatial.transform import Rotation


def _held_out(n, drop):
    times = np.arange(n) / 30.0
    frames = [None if k in drop else SimpleNamespace(body_id=1) for k in range(n)]
    return HeldOutInput(None, times, np.arange(n), 0, n, frames)


def test_alignment_recovers_frames_from_the_stamp_pattern():
    rng = np.random.default_rng(0)
    held_out = _held_out(200, drop={17, 18, 90})
    heard = [k for k in range(25, 200) if k not in {90}]  # start-up lost the first 25
    offset = 1_797_000_000 * 10**9 + 123_456_789
    stamps = offset + np.round(held_out.stream_times[heard] * 1e9).astype(np.int64)
    stamps += rng.integers(-2000, 2000, size=len(stamps))  # rounding of the bridge clock
    # A fallback message after the end falls off the grid and is left out.
    stamps = np.append(stamps, stamps[-1] + 250_000_000 + 7_000_000)
    index, found = align_outputs(stamps, np.zeros((len(stamps), 40)), held_out)
    assert list(index[:-1]) == heard and index[-1] == -1
    assert abs(found - offset) < 10_000


def test_alignment_breaks_ties_with_the_offline_output():
    held_out = _held_out(60, drop=set())
    heard = list(range(10, 60))
    stamps = 5 * 10**9 + np.round(held_out.stream_times[heard] * 1e9).astype(np.int64)
    rng = np.random.default_rng(1)
    outputs = rng.normal(size=(60, 40))

    @dataclasses.dataclass
    class Result:
        positions: np.ndarray

    offline = [Result(row) for row in outputs]
    index, _ = align_outputs(stamps, outputs[heard], held_out, offline)
    assert list(index) == heard


def test_stage_runner_names_the_failing_stage():
    messages = []

    class Sink:
        def write(self, text):
            messages.append(text)

        def flush(self):
            pass

    runner = StageRunner(['first', 'second'], stream=Sink())
    with runner.stage('first', 'doing the first thing'):
        pass
    with pytest.raises(StageError, match='stage "second" failed: ValueError: bad input'):
        with runner.stage('second', 'doing the second thing'):
            raise ValueError('bad input')
    assert 'first' in runner.timings and 'second' not in runner.timings
    assert any('(1/2) doing the first thing' in m for m in messages)


@pytest.fixture(scope='module')
def posed():
    skeleton = reference_skeleton()
    n = 12
    rotations = np.tile([0.0, 0.0, 0.0, 1.0], (n, len(skeleton.names), 1))
    curl = np.linspace(0.0, 1.2, n)
    for j, name in enumerate(skeleton.names):
        if 'HandIndex' in name or 'HandMiddle' in name:
            rotations[:, j] = Rotation.from_euler('Z', curl[:, None]).as_quat()
    motion = Motion.from_local(skeleton, 1 / 30, rotations, np.tile([0, 1.0, 0], (n, 1)))
    mapping = resolve_mapping(None, skeleton)
    return motion, mapping, PoseBuilder(motion, mapping)


def test_poses_from_the_takes_own_angles_match_the_mocap_hand(posed):
    motion, mapping, builder = posed
    positions, rotations = forward_kinematics(motion)
    for side, s in (('left', 'l'), ('right', 'r')):
        pose = builder.hand(side, finger_angles(motion, mapping, side))
        # The mocap's own index tip, in the same palm frame: angles -> pose loses nothing
        # for these one-axis bends.
        wrist = mapping.index_of(f'wrist_{s}')
        j, offset = mapping.tip(side, 'index')
        tip = positions[:, j] + Rotation.from_quat(rotations[:, j]).apply(offset)
        local = Rotation.from_quat(rotations[:, wrist]).inv().apply(tip - positions[:, wrist])
        np.testing.assert_allclose(pose.chains[:, 1, 4], local @ builder.basis[side].T,
                                   atol=1e-6)
        assert np.ptp(pose.chains[:, 1, 4, 2]) > 0.02  # the tip really moves
    n = motion.n_frames
    left = builder.hand('left', np.zeros((n, 20))).chains[0]
    right = builder.hand('right', np.zeros((n, 20))).chains[0]
    np.testing.assert_allclose(left, right, atol=1e-6)  # mirrored hands drawn alike


def test_renderer_draws_changing_frames_and_writes_a_gif(posed, tmp_path):
    motion, mapping, builder = posed
    n = motion.n_frames
    truth = {s: builder.hand(s, finger_angles(motion, mapping, s)) for s in ('left', 'right')}
    flat = {s: builder.hand(s, np.zeros((n, 20))) for s in ('left', 'right')}
    screen = np.stack([np.cross(mapping.up_vector(), mapping.forward_vector()),
                       mapping.up_vector()])
    data = AnimationData('test', np.arange(n) / 30, builder.body(), screen, truth, flat,
                         ['ok'] * n, {s: ['P3'] * n for s in truth},
                         {s: ['ok'] * n for s in truth})
    renderer = AnimationRenderer(data, size=(4.8, 2.7), dpi=50)
    first, last = renderer.draw(0), renderer.draw(n - 1)
    assert first.shape == (135, 240, 3) and first.dtype == np.uint8
    assert np.abs(first.astype(int) - last).sum() > 0
    path = tmp_path / 'a.gif'
    assert render_animation(data, path, step=2, png_path=tmp_path / 'f.png', size=(4.8, 2.7),
                            dpi=50, progress=False) == 6
    with Image.open(path) as gif:
        assert gif.n_frames == 6
    assert Image.open(tmp_path / 'f.png').size == (240, 135)


def test_gesture_votes_are_scaled_by_hand_engagement_as_the_evaluation_scales_them(tmp_path):
    generate_corpus(tmp_path / 'corpus', seed=3, progress=False, takes=default_takes(3, 0))
    takes = load_takes([tmp_path / 'corpus'])
    take = takes[0]
    held_out = build_input(take, tmp_path / 'stream.jsonl', seed=5, lead_in_s=0.0)
    classes = sorted({x for t in takes for x in t.labels if x})
    decoy = 'large'

    def hand(label):
        return SimpleNamespace(estimate=SimpleNamespace(valid=label is not None, phase=0,
                                                        label=label))

    # The idle left hand votes the decoy on every frame, the right hand the truth on two of
    # three: counted alike the left hand wins; scaled by engagement the working hand does.
    offline = []
    for j, frame in enumerate(held_out.frames):
        k = held_out.frame_index[j]
        if frame is None or k < 0:
            offline.append(None)
            continue
        right = take.labels[k] or None if k % 3 else None
        offline.append(SimpleNamespace(hands={'left': hand(decoy), 'right': hand(right)}))
    rest = fitted_spec(takes[1:], TrainingParams())[0].rest_wrist
    one_handed = {'attention', 'small', 'turn', 'wipe'}
    weighted = _read_out(take, held_out, offline, len(take), classes, rest)[2]
    plain = _read_out(take, held_out, offline, len(take), classes)[2]
    checked = [(w, p) for w, p in zip(weighted, plain) if w[0] in one_handed]
    assert checked
    for (true, estimated, _, _), (_, plain_estimate, _, _) in checked:
        assert estimated == true and plain_estimate == decoy
