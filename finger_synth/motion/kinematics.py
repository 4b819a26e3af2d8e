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
Forward kinematics of a BVH skeleton: global joint positions and rotations per frame.

A joint's global rotation is its parent's global rotation composed with its local rotation,
``R_j = R_parent(j) * L_j``; its global position is ``p_j = p_parent(j) + R_parent(j) t_j`` with
``t_j`` the local translation (OFFSET, or position channels). The root's parent frame is the
mocap world frame (Y-up by BVH habit).
"""

import numpy as np
from scipy.spatial.transform import Rotation


def global_transforms(parents, local_rotations, local_translations):
    """
    Chain local transforms down the hierarchy.

    Parameters
    ----------
    parents : array_like, shape (J,) int
        Parent index per joint, -1 for roots; parents precede their children.
    local_rotations : array_like, shape (F, J, 4)
        Local rotations, quaternions xyzw.
    local_translations : array_like, shape (F, J, 3)
        Local translations, metres.

    Returns
    -------
    positions : np.ndarray, shape (F, J, 3)
        Global joint positions, metres.
    rotations : np.ndarray, shape (F, J, 4)
        Global joint rotations, quaternions xyzw.

    """
    parents = np.asarray(parents, dtype=int)
    local_rotations = np.asarray(local_rotations, dtype=float)
    local_translations = np.asarray(local_translations, dtype=float)
    n_joints = parents.shape[0]
    if local_rotations.ndim != 3 or local_rotations.shape[1:] != (n_joints, 4):
        raise ValueError(f'local_rotations must have shape (F, {n_joints}, 4), '
                         f'got {local_rotations.shape}')
    n_frames = local_rotations.shape[0]
    if local_translations.shape != (n_frames, n_joints, 3):
        raise ValueError(f'local_translations must have shape ({n_frames}, {n_joints}, 3), '
                         f'got {local_translations.shape}')
    positions = np.zeros((n_frames, n_joints, 3))
    rotations = np.zeros((n_frames, n_joints, 4))
    if n_frames == 0:
        return positions, rotations
    global_rot = [None] * n_joints
    for j in range(n_joints):
        local = Rotation.from_quat(local_rotations[:, j])
        parent = parents[j]
        if parent < 0:
            global_rot[j] = local
            positions[:, j] = local_translations[:, j]
        else:
            if not parent < j:
                raise ValueError(f'joint {j} has parent {parent}: parents must come first')
            global_rot[j] = global_rot[parent] * local
            positions[:, j] = (positions[:, parent]
                               + global_rot[parent].apply(local_translations[:, j]))
        rotations[:, j] = global_rot[j].as_quat()
    return positions, rotations


def forward_kinematics(motion):
    """
    Compute global joint positions and rotations of a take.

    Parameters
    ----------
    motion : finger_synth.motion.bvh.Motion
        The take (F frames, J joints).

    Returns
    -------
    positions : np.ndarray, shape (F, J, 3)
        Global joint positions in the mocap world frame, metres.
    rotations : np.ndarray, shape (F, J, 4)
        Global joint rotations, quaternions xyzw.

    """
    return global_transforms(motion.skeleton.parents, motion.local_rotations(),
                             motion.local_translations())


def end_site_positions(motion, positions, rotations):
    """
    Compute the global End Site positions of a take.

    Parameters
    ----------
    motion : finger_synth.motion.bvh.Motion
        The take; its skeleton's ``end_sites`` are used.
    positions : array_like, shape (F, J, 3)
        Global joint positions from forward_kinematics, metres.
    rotations : array_like, shape (F, J, 4)
        Global joint rotations from forward_kinematics, xyzw.

    Returns
    -------
    dict[int, np.ndarray of shape (F, 3)]
        Joint index -> global position of its End Site, metres.

    """
    positions = np.asarray(positions, dtype=float)
    rotations = np.asarray(rotations, dtype=float)
    out = {}
    for j, offset in motion.skeleton.end_sites.items():
        if positions.shape[0] == 0:
            out[j] = np.zeros((0, 3))
            continue
        out[j] = positions[:, j] + Rotation.from_quat(rotations[:, j]).apply(offset)
    return out


def rest_positions(skeleton):
    """
    Compute the rest pose (zero rotation on every joint, every joint at its OFFSET).

    Parameters
    ----------
    skeleton : finger_synth.motion.bvh.Skeleton
        The skeleton (J joints).

    Returns
    -------
    joints : np.ndarray, shape (J, 3)
        Global joint positions in the rest pose, metres (root at its OFFSET).
    end_sites : dict[int, np.ndarray of shape (3,)]
        Joint index -> global End Site position in the rest pose, metres.

    """
    joints = np.zeros((skeleton.n_joints, 3))
    for j, parent in enumerate(skeleton.parents):
        joints[j] = skeleton.offsets[j] + (joints[parent] if parent >= 0 else 0.0)
    end_sites = {j: joints[j] + o for j, o in skeleton.end_sites.items()}
    return joints, end_sites
