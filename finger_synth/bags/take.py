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

"""
Record a mocap take through the simulated sensor as a rosbag2, as the live graph would see it.

Topics (all stamped with the sensor time, ``start_stamp_ns`` + frame time):

- ``/tf_static``: the sensor mount ``world_frame -> sensor_frame`` and the hand URDF
  attachments of body 1, as the bridge publishes them (transient-local);
- ``/tf``: one TFMessage per sensor frame, the bridge's exact conversion
  (:func:`finger_synth.sensor.tf_layout.skeleton_transforms`): frames ``<joint>_<body_id>``,
  untracked joints left out, dropped frames absent;
- ``/skeleton_markers``: the skeleton as a MarkerArray (:mod:`finger_synth.bags.markers`);
- ``/body_tracking``: the joints' tracking states (DiagnosticArray), as the bridge sends them;
- ``/finger_joint_states_ground_truth``: the take's own finger angles (both hands, the URDF's
  ``lh_*``/``rh_*`` names) at every 30 Hz frame, for comparison with the synthesized output.
"""

from dataclasses import dataclass, field
from pathlib import Path
import sys

from finger_synth.bags import messages
from finger_synth.bags.markers import skeleton_markers, tracking_status
from finger_synth.bags.writer import BagRecorder
from finger_synth.motion.finger_angles import finger_angles, joint_names
from finger_synth.motion.sides import SIDES
from finger_synth.motion.take import read_take
from finger_synth.sensor.kinect import JOINT_INDEX
from finger_synth.sensor.projection import CameraPose, project_to_sensor
from finger_synth.sensor.simulator import KINECT_RATE, SensorNoise, SimulatedSensor
from finger_synth.sensor.tf_layout import (DEFAULT_SENSOR_FRAME, hand_mount_transforms,
                                           joint_frame_name, mount_transform,
                                           skeleton_transforms)
import numpy as np

# 2026-01-01T00:00:00Z: a fixed, non-zero start keeps bags reproducible (stamp 0 means
# "latest" to tf2 lookups).
DEFAULT_START_STAMP_NS = 1_767_225_600 * 10**9
GROUND_TRUTH_TOPIC = '/finger_joint_states_ground_truth'
MARKER_TOPIC = '/skeleton_markers'
TRACKING_TOPIC = '/body_tracking'
# The bridge's default sensor mount (kinect_bridge parameter mount_xyz).
DEFAULT_MOUNT_XYZ = (0.0, 0.0, 1.0)


@dataclass
class RecordedTake:
    """What :func:`record_take` wrote: the bag path and per-topic counts, plus the data."""

    path: Path
    counts: dict
    sensor_frames: int
    truth_frames: int
    start_stamp_ns: int
    truth_times: np.ndarray = field(repr=False)
    truth: dict = field(repr=False)
    sensor: object = field(repr=False)


def ground_truth(take, rate=KINECT_RATE):
    """
    Return the take's finger angles at the sensor rate.

    Parameters
    ----------
    take : MocapTake
        The mocap take (any frame rate) with its mapping.
    rate : float
        Output rate, Hz.

    Returns
    -------
    times : np.ndarray, shape (K,)
        Seconds from the first frame.
    truth : dict[str, np.ndarray]
        Side -> (K, 20) finger angles, radians.

    """
    resampled = take.at_rate(rate)
    times = np.arange(resampled.n_frames) / rate
    return times, {side: finger_angles(resampled, take.mapping, side) for side in SIDES}


def write_take_bag(out_dir, sensor, truth_times, truth, storage='mcap',
                   sensor_frame=DEFAULT_SENSOR_FRAME, world_frame='world',
                   mount_xyz=DEFAULT_MOUNT_XYZ, mount_rpy=(0.0, 0.0, 0.0),
                   start_stamp_ns=DEFAULT_START_STAMP_NS, truth_topic=GROUND_TRUTH_TOPIC,
                   marker_topic=MARKER_TOPIC, extra_joint_states=None, progress=None):
    """
    Write sensor frames and ground truth (and optionally other JointStates) to a new bag.

    Parameters
    ----------
    out_dir
        bag directory to create (must not exist).
    sensor
        SensorSkeleton (Kinect camera space), times in seconds from the take's start.
    truth_times
        (K,) seconds of the ground-truth frames.
    truth
        {'left': (K, 20), 'right': (K, 20)} radians.
    storage
        ``'mcap'`` or ``'sqlite3'``.
    sensor_frame
        parent frame of the skeleton frames.
    world_frame
        parent frame of the sensor mount on ``/tf_static``.
    mount_xyz
        (3,) metres, the sensor in ``world_frame`` (default: the bridge's).
    mount_rpy
        (3,) radians.
    start_stamp_ns
        stamp of time 0 (int, nanoseconds).
    truth_topic
        topic of the ground-truth JointState.
    marker_topic
        topic of the skeleton MarkerArray.
    extra_joint_states
        optional {topic: (times (M,) s, names (N,), positions (M, N) radians)}; rows with
        a NaN are left out.
    progress
        optional callable(done, total) for progress reports.

    Returns
    -------
    dict: messages written per topic.

    """
    names = joint_names('left') + joint_names('right')
    start_stamp_ns = int(start_stamp_ns)
    # As the synthesis node stamps its output: the body's root frame tells bodies apart.
    body_frame = joint_frame_name(JOINT_INDEX['SpineBase'], sensor.body_id)

    events = _bag_events(start_stamp_ns, sensor.times, truth_times, extra_joint_states)
    # Every stamp a Time can hold, checked before the bag exists (not half a bag left behind).
    for stamp_ns in (start_stamp_ns, events[-1][0] if events else start_stamp_ns):
        messages.time_msg(stamp_ns)
    with BagRecorder(out_dir, storage) as bag:
        static = [mount_transform(world_frame, sensor_frame, mount_xyz, mount_rpy)]
        static += hand_mount_transforms(sensor_frame, sensor.body_id)
        bag.write_tf(start_stamp_ns, static, static=True)
        for n, (stamp_ns, kind, index, topic) in enumerate(events):
            if kind == 0:
                positions = np.concatenate([truth['left'][index], truth['right'][index]])
                bag.write_joint_state(truth_topic, stamp_ns, names, positions,
                                      frame_id=body_frame)
            elif kind == 2:
                _, extra_names, values = extra_joint_states[topic]
                bag.write_joint_state(topic, stamp_ns, extra_names, values[index],
                                      frame_id=body_frame)
            else:
                _write_sensor_frame(bag, stamp_ns, sensor.frame(index), sensor_frame,
                                    marker_topic)
            if progress is not None:
                progress(n + 1, len(events))
        return dict(bag.counts)


def _bag_events(start_stamp_ns, sensor_times, truth_times, extra_joint_states):
    """
    Order the messages of a take bag by stamp.

    Returns
    -------
    list of (stamp_ns, kind, index, topic): kind 0 a ground-truth frame, 1 a sensor frame,
    2 a row of ``extra_joint_states[topic]`` (rows with a NaN are left out); ties keep
    ground truth first.

    """
    def stamp(t):
        return start_stamp_ns + int(round(float(t) * 1e9))

    events = sorted([(stamp(t), 1, i, None) for i, t in enumerate(sensor_times)]
                    + [(stamp(t), 0, k, None) for k, t in enumerate(truth_times)])
    for topic, (times, _, values) in (extra_joint_states or {}).items():
        values = np.asarray(values, dtype=float)
        events += [(stamp(t), 2, m, topic) for m, t in enumerate(times)
                   if np.isfinite(values[m]).all()]
    events.sort(key=lambda e: e[:3])
    return events


def _write_sensor_frame(bag, stamp_ns, frame, sensor_frame, marker_topic):
    """Write one sensor frame's TF, tracking report and markers (nothing when untracked)."""
    transforms = skeleton_transforms(frame, sensor_frame)
    if not transforms:
        return
    bag.write_tf(stamp_ns, transforms)
    report = messages.diagnostic_array_message(
        stamp_ns, sensor_frame, [tracking_status(frame, len(transforms))])
    bag.write_message(TRACKING_TOPIC, messages.DIAGNOSTIC_ARRAY, report, stamp_ns)
    bag.write_markers(marker_topic, stamp_ns, skeleton_markers(stamp_ns, frame, sensor_frame))


def record_take(bvh_path, out_dir, storage='mcap', scale=None, mapping=None,
                noise=None, seed=0, camera=CameraPose(), sensor_frame=DEFAULT_SENSOR_FRAME,
                world_frame='world', mount_xyz=DEFAULT_MOUNT_XYZ, mount_rpy=(0.0, 0.0, 0.0),
                start_stamp_ns=DEFAULT_START_STAMP_NS, truth_topic=GROUND_TRUTH_TOPIC,
                marker_topic=MARKER_TOPIC, progress=True):
    """
    Record ``bvh_path`` through the simulated sensor into a new bag directory ``out_dir``.

    Parameters
    ----------
    bvh_path
        the mocap take (BVH).
    out_dir
        bag directory to create (must not exist).
    storage
        ``'mcap'`` or ``'sqlite3'``.
    scale
        BVH unit scale (0.01 for centimetre files; None: detect, as training does).
    mapping
        skeleton mapping spec for ``resolve_mapping`` (None: detect).
    noise
        SensorNoise (None: the simulator's defaults, near a Kinect v2).
    seed
        seed of the simulated sensor.
    camera
        CameraPose of the simulated sensor.
    sensor_frame, world_frame, mount_xyz, mount_rpy, start_stamp_ns, truth_topic, marker_topic
        as for :func:`write_take_bag`.
    progress
        report progress on stderr.

    Returns
    -------
    RecordedTake

    """
    take = read_take(bvh_path, mapping, scale)
    clean = project_to_sensor(take.at_rate(KINECT_RATE), take.mapping, camera)
    sensor = SimulatedSensor(SensorNoise() if noise is None else noise, seed).apply(clean)
    times, truth = ground_truth(take)
    name = Path(bvh_path).name

    def report(done, total):
        if done % 300 == 1 or done == total:
            print(f'[bag] {name}: {done}/{total} frames (sensor and ground truth)',
                  file=sys.stderr, flush=True)

    counts = write_take_bag(out_dir, sensor, times, truth, storage, sensor_frame, world_frame,
                            mount_xyz, mount_rpy, start_stamp_ns, truth_topic, marker_topic,
                            progress=report if progress else None)
    return RecordedTake(Path(out_dir), counts, len(sensor), len(times), int(start_stamp_ns),
                        times, truth, sensor)
