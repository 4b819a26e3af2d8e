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
Resample a take to another frame rate: slerp for rotations, linear for positions.

The output starts at the first input frame and keeps every output time that lies within
the input (``t_k = k / fps <= duration``). The channel layout is kept: a joint's rotation is
slerped as a whole and written back as Euler angles in its own channel order. Joints with
fewer than three rotation channels interpolate the angles linearly, which is the slerp for a
single axis.
"""

import math

from finger_synth.motion.bvh import Motion, quaternions_to_euler
import numpy as np
from scipy.spatial.transform import Rotation, Slerp


def resample_times(n_frames, frame_time, fps):
    """
    Return the output times of a resampling.

    Parameters
    ----------
    n_frames : int
        Number of input frames.
    frame_time : float
        Input seconds per frame.
    fps : float
        Output frames per second.

    Returns
    -------
    np.ndarray, shape (K,)
        Seconds from the first input frame, step ``1 / fps``, none past the last input frame.

    """
    if n_frames == 0:
        return np.zeros(0)
    duration = (n_frames - 1) * frame_time
    # A hair of tolerance keeps the last frame when duration * fps is an integer up to rounding.
    count = int(math.floor(duration * fps + 1e-6)) + 1
    return np.arange(count) / fps


def resample(motion, fps):
    """
    Resample a take to ``fps`` frames per second.

    Parameters
    ----------
    motion : finger_synth.motion.bvh.Motion
        The take (F frames at ``motion.fps``).
    fps : float
        Output frame rate, frames per second (> 0).

    Returns
    -------
    Motion
        Same skeleton and channel layout, ``frame_time = 1 / fps``, K frames
        (see ``resample_times``).

    """
    fps = float(fps)
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f'fps must be positive and finite, got {fps}')
    skel = motion.skeleton
    times_in = motion.times()
    times_out = resample_times(motion.n_frames, motion.frame_time, fps)
    if motion.n_frames <= 1:
        return Motion(skel.copy(), 1.0 / fps, motion.values[:len(times_out)].copy())
    times_out = np.minimum(times_out, times_in[-1])
    values = np.empty((len(times_out), skel.n_channels))
    for j, start in enumerate(skel.channel_starts()):
        chans = skel.channels[j]
        rot_cols = [start + k for k, c in enumerate(chans) if c.endswith('rotation')]
        pos_cols = [start + k for k, c in enumerate(chans) if c.endswith('position')]
        for col in pos_cols:
            values[:, col] = np.interp(times_out, times_in, motion.values[:, col])
        if len(rot_cols) == 3:
            order = ''.join(chans[c - start][0] for c in rot_cols)
            rotations = Rotation.from_euler(order, motion.values[:, rot_cols], degrees=True)
            quats = Slerp(times_in, rotations)(times_out).as_quat()
            values[:, rot_cols] = quaternions_to_euler(quats, order)
        else:
            for col in rot_cols:
                values[:, col] = np.interp(times_out, times_in, motion.values[:, col])
    return Motion(skel.copy(), 1.0 / fps, values)
