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

"""The azure_kinect mapping (K4ABT body markers -> Kinect v2) and the simulated source."""

from finger_synth.corpus.generator import generate_take, take_provider, TakeSpec
from finger_synth.motion.bvh_writer import write_bvh
from finger_synth.sensor.kinect import JOINT_INDEX, JOINTS, N_JOINTS, TrackingState
from finger_synth.sources.azure_kinect import (AzureKinectSource, frames_from_markers,
                                               K4ABT_INDEX, K4ABT_JOINTS, KINECT_FROM_K4ABT,
                                               MarkerFields)
from finger_synth.sources.base import PacedPlayback, SourceError
from finger_synth.sources.simulated import SimulatedSource

import numpy as np
import pytest


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def k4abt_body(body_id, seed=0):
    """32 joint markers of one body in depth_camera_link (x right, y down, z forward)."""
    rng = np.random.default_rng(seed)
    positions = rng.uniform(-0.8, 0.8, size=(len(K4ABT_JOINTS), 3)) + [0.0, 0.0, 2.0]
    markers = [(body_id * 100 + j, *positions[j]) for j in range(len(K4ABT_JOINTS))]
    return positions, markers


def test_every_kinect_joint_maps_to_the_k4abt_joint_of_the_same_role():
    assert len(K4ABT_JOINTS) == 32 and len(KINECT_FROM_K4ABT) == N_JOINTS
    names = {kinect: K4ABT_JOINTS[k] for kinect, k in zip(JOINTS, KINECT_FROM_K4ABT)}
    assert names['WristRight'] == 'WRIST_RIGHT' and names['HandTipLeft'] == 'HANDTIP_LEFT'
    assert names['SpineBase'] == 'PELVIS' and names['SpineShoulder'] == 'SPINE_CHEST'
    assert len(set(KINECT_FROM_K4ABT)) == N_JOINTS


def test_markers_become_kinect_camera_space_frames_per_body():
    p1, m1 = k4abt_body(1, 0)
    p3, m3 = k4abt_body(3, 1)
    frames, dropped = frames_from_markers(m3 + m1, time=12.25)
    assert dropped == [] and [f.body_id for f in frames] == [1, 3]
    wrist = frames[0].positions[JOINT_INDEX['WristLeft']]
    x, y, z = p1[K4ABT_INDEX['WRIST_LEFT']]
    np.testing.assert_allclose(wrist, [-x, -y, z])  # right/down/forward -> left/up/out
    assert (frames[0].tracking == TrackingState.TRACKED).all()
    assert frames[1].time == 12.25
    # Orientations are derived in the Kinect convention, so the bone axis is y.
    assert np.isfinite(frames[0].orientations[JOINT_INDEX['ElbowRight']]).all()


def test_missing_and_bad_markers_are_left_out_or_dropped():
    _, markers = k4abt_body(2)
    markers = [m for m in markers if m[0] != 200 + K4ABT_INDEX['HAND_RIGHT']]
    markers += [(2 * 100 + 40, 0.0, 0.0, 1.0), (-5, 0.0, 0.0, 1.0),
                (2 * 100 + 27, np.nan, 0.0, 1.0)]
    (frame,), dropped = frames_from_markers(markers, 1.0)
    assert frame.tracking[JOINT_INDEX['HandRight']] == TrackingState.NOT_TRACKED
    assert np.isnan(frame.positions[JOINT_INDEX['HandRight']]).all()
    assert len(dropped) == 3
    many = [m for b in range(1, 9) for m in k4abt_body(b, b)[1]]
    frames, dropped = frames_from_markers(many, 1.0, max_bodies=6)
    assert [f.body_id for f in frames] == [1, 2, 3, 4, 5, 6] and len(dropped) == 1


def test_source_checks_the_frame_and_queues_frames():
    warnings = []
    source = AzureKinectSource(warn=warnings.append)
    _, markers = k4abt_body(1)
    assert source.handle_markers(markers, 3.0, 'rgb_camera_link') == []
    assert 'rgb_camera_link' in warnings[0]
    assert len(source.handle_markers(markers, 3.0, 'depth_camera_link')) == 1
    assert [f.time for f in source.poll()] == [3.0] and source.time_base == 'ros'


def test_marker_array_fields_use_the_first_header_and_skip_other_actions():
    source = AzureKinectSource()
    _, markers = k4abt_body(1)
    fields = [MarkerFields(int(i), True, x, y, z, 3, 250_000_000, 'depth_camera_link')
              for i, x, y, z in markers]
    deleted = MarkerFields(999, False, 9.0, 9.0, 9.0, 7, 0, 'elsewhere')
    frames = source.handle_marker_array([fields[0], deleted] + fields[1:])
    assert [(f.body_id, f.time) for f in frames] == [(1, 3.25)]
    np.testing.assert_allclose(frames[0].positions,
                               source.handle_markers(markers, 3.25)[0].positions)
    assert source.handle_marker_array([deleted]) == []
    assert source.handle_marker_array([]) == []


def test_paced_playback_refuses_bad_input():
    with pytest.raises(SourceError, match='no frames'):
        PacedPlayback([])
    with pytest.raises(SourceError, match='increase'):
        PacedPlayback([(1.0, []), (1.0, [])])
    with pytest.raises(SourceError, match='speed'):
        PacedPlayback([(1.0, [])], speed=0.0)


@pytest.fixture(scope='module')
def take_path(tmp_path_factory):
    motion, _, _ = generate_take(TakeSpec('t', 'freeform', 0, n_gestures=1), seed=3, fps=60)
    path = tmp_path_factory.mktemp('take') / 'take.bvh'
    write_bvh(motion, path)
    return path


def test_simulated_source_plays_the_take_at_the_sensor_rate_and_loops(take_path):
    clock = FakeClock()
    source = SimulatedSource(take_provider(take_path), noise=False, rate=30.0)
    source.start()
    source._playback.clock = clock
    assert source.period == pytest.approx(1.0 / 30.0)
    (first,) = source.poll()
    assert first.body_id == 1 and first.time == 0.0
    n = len(source.skeletons[0])
    frames = []
    for _ in range(n):
        clock.now += 1.0 / 30.0
        frames.extend(source.poll())
    assert len(frames) == n  # one full take, then the first frame of the next loop
    times = [first.time] + [f.time for f in frames]
    np.testing.assert_allclose(np.diff(times), 1.0 / 30.0, atol=1e-9)
    wrist = JOINT_INDEX['WristRight']
    np.testing.assert_allclose(frames[-1].positions[wrist], first.positions[wrist])


def test_simulated_bodies_are_spread_apart_with_their_own_ids(take_path):
    source = SimulatedSource(take_provider(take_path), noise=True, seed=1, bodies=3,
                             body_spacing=1.0)
    source.start()
    frames = source.poll()
    assert sorted(f.body_id for f in frames) == [1, 2, 3]
    bases = {f.body_id: f.positions[JOINT_INDEX['SpineBase']] for f in frames}
    spread = bases[3][0] - bases[1][0]
    assert 1.5 < spread < 2.5  # two spacings apart, give or take the different take moments
    with pytest.raises(SourceError, match='bodies'):
        SimulatedSource(take_provider(take_path), bodies=0)


def test_simulated_source_names_a_bad_take(tmp_path):
    bad = tmp_path / 'bad.bvh'
    bad.write_text('HIERARCHY\nROOT\n')
    with pytest.raises(SourceError, match='bad.bvh'):
        SimulatedSource(take_provider(bad)).start()
    with pytest.raises(SourceError, match='rep99: no such take'):
        SimulatedSource(take_provider('corpus:rep99')).start()
    # A corpus take brings its own rig: a mapping given with it would go unused, so it is refused.
    with pytest.raises(SourceError, match=r"corpus:rep01: a mapping \('foo'\) applies to a BVH"):
        SimulatedSource(take_provider('corpus:rep01', mapping='foo')).start()
