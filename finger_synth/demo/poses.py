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
Drawable poses: the take's arms with the fingers posed from finger angles (truth or output).

Ground truth and synthesized fingers go through the same path (angles -> local rotations by
:func:`finger_synth.motion.finger_angles.finger_local_rotations` -> forward kinematics), so
the two pictures differ only where the angles differ.
"""

from dataclasses import dataclass

from finger_synth.motion.finger_angles import finger_local_rotations
from finger_synth.motion.kinematics import global_transforms
from finger_synth.motion.mapping import FINGERS
import numpy as np
from scipy.spatial.transform import Rotation

ARM_ROLES = {'left': ('shoulder_l', 'elbow_l', 'wrist_l'),
             'right': ('shoulder_r', 'elbow_r', 'wrist_r')}
TRUNK_ROLES = ('root', 'spine', 'neck', 'head')


@dataclass
class HandPose:
    """
    One hand over time, in a palm frame fixed to the wrist.

    ``chains`` is (F, 5, 5, 3): per frame and finger (thumb..little) the points wrist, joint
    1, 2, 3, tip in metres along the palm axes of :func:`palm_basis` (along the fingers,
    across the palm, back-of-hand normal); ``palm`` is (F, 5, 3): wrist, index1, middle1,
    ring1, little1.
    """

    chains: np.ndarray
    palm: np.ndarray


def _unit(v):
    return v / np.linalg.norm(v)


def palm_basis(rest_positions, mapping, side, up):
    """
    Return a (3, 3) matrix whose rows are the palm axes of ``side`` at rest.

    Rows: along the middle finger, across the palm (index minus little, orthogonalised), and
    the back-of-hand normal, signed toward the world ``up`` in the rest pose (a palms-down
    T-pose shows the back of both hands the same way up).
    """
    s = 'l' if side == 'left' else 'r'
    wrist = rest_positions[mapping.index_of(f'wrist_{s}')]
    along = _unit(rest_positions[mapping.index_of(f'middle1_{s}')] - wrist)
    across = (rest_positions[mapping.index_of(f'index1_{s}')]
              - rest_positions[mapping.index_of(f'little1_{s}')])
    across = _unit(across - along * np.dot(across, along))
    normal = np.cross(along, across)
    if np.dot(normal, up) < 0:
        normal = -normal
    return np.stack([along, across, normal])


class PoseBuilder:
    """
    Pose the take's skeleton with given finger angles and cut out arms and hands.

    Parameters
    ----------
    motion
        the take at the animation's rate (F frames), a finger_synth Motion.
    mapping
        its SkeletonMapping.

    """

    def __init__(self, motion, mapping):
        self.motion = motion
        self.mapping = mapping
        self.skeleton = motion.skeleton
        self._local = motion.local_rotations()
        self._translations = motion.local_translations()
        rest_rotations = np.tile([0.0, 0.0, 0.0, 1.0], (1,) + self._local.shape[1:2] + (1,))
        rest, _ = global_transforms(self.skeleton.parents, rest_rotations,
                                    self._translations[:1])
        up = mapping.up_vector()
        self.basis = {side: palm_basis(rest[0], mapping, side, up)
                      for side in ('left', 'right')}

    def body(self):
        """
        Return the arms and trunk: dict of polylines, each (F, P, 3) metres, mocap world.

        Keys: ``'trunk'`` (root, spine, neck, head), ``'left'`` and ``'right'`` (neck,
        shoulder, elbow, wrist).
        """
        positions, _ = global_transforms(self.skeleton.parents, self._local, self._translations)
        out = {'trunk': positions[:, [self.mapping.index_of(r) for r in TRUNK_ROLES]]}
        neck = self.mapping.index_of('neck')
        for side, roles in ARM_ROLES.items():
            out[side] = positions[:, [neck] + [self.mapping.index_of(r) for r in roles]]
        return out

    def hand(self, side, angles):
        """
        Pose one hand from finger angles.

        Parameters
        ----------
        side
            'left' or 'right'.
        angles
            (F, 20) radians in FINGER_JOINTS order (NaN rows: the rest pose).

        Returns
        -------
        HandPose in the palm frame of :func:`palm_basis` (wrist at the origin).

        """
        angles = np.nan_to_num(np.asarray(angles, dtype=float))
        local = self._local.copy()
        for joint, rotation in finger_local_rotations(self.skeleton, self.mapping, side,
                                                      angles).items():
            local[:, joint] = rotation
        positions, rotations = global_transforms(self.skeleton.parents, local,
                                                 self._translations)
        s = 'l' if side == 'left' else 'r'
        wrist = self.mapping.index_of(f'wrist_{s}')
        # Express everything in the wrist's own frame, then in the palm axes of the rest pose.
        to_wrist = Rotation.from_quat(rotations[:, wrist]).inv()
        basis = self.basis[side]

        def palm_frame(points):
            return to_wrist.apply(points - positions[:, wrist]) @ basis.T

        n_frames = positions.shape[0]
        chains = np.zeros((n_frames, len(FINGERS), 5, 3))
        for f, finger in enumerate(FINGERS):
            joints = self.mapping.finger_indices(side, finger)
            for k, joint in enumerate(joints):
                chains[:, f, k + 1] = palm_frame(positions[:, joint])
            tip = self.mapping.tip(side, finger)
            if tip is None:
                chains[:, f, 4] = chains[:, f, 3]
            else:
                j, offset = tip
                chains[:, f, 4] = palm_frame(positions[:, j]
                                             + Rotation.from_quat(rotations[:, j]).apply(offset))
        palm = np.concatenate([np.zeros((n_frames, 1, 3)), chains[:, 1:, 1]], axis=1)
        return HandPose(chains, palm)
