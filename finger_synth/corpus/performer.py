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
Synthetic performers: the reference Vicon-named rig with per-person body proportions.

Each take of the synthetic corpus is "performed" by a different body: overall size and the
lengths of spine, neck, clavicles, upper arms, forearms, hands, fingers and legs are drawn
independently, so a model trained on some takes meets new proportions in the others.
"""

import dataclasses

from finger_synth.motion.reference_rig import reference_skeleton
import numpy as np


# Joint-name patterns (Vicon naming, either side) -> the body segment whose length they set.
_SEGMENTS = {
    'spine': ('Spine', 'Spine1', 'Spine2'),
    'neck': ('Neck', 'Head'),
    'clavicle': ('LeftArm', 'RightArm'),
    'upper_arm': ('LeftForeArm', 'RightForeArm'),
    'forearm': ('LeftHand', 'RightHand'),
    'thigh': ('LeftLeg', 'RightLeg'),
    'shin': ('LeftFoot', 'RightFoot'),
}


@dataclasses.dataclass(frozen=True)
class Proportions:
    """
    Length multipliers of one performer, relative to the reference rig (1.0 = reference).

    ``size`` scales the whole body; the others scale one segment on top of it. ``hand``
    scales the palm and every finger bone, ``fingers`` the finger bones once more.
    """

    size: float = 1.0
    spine: float = 1.0
    neck: float = 1.0
    clavicle: float = 1.0
    upper_arm: float = 1.0
    forearm: float = 1.0
    hand: float = 1.0
    fingers: float = 1.0
    thigh: float = 1.0
    shin: float = 1.0

    @classmethod
    def sample(cls, rng, size_spread=0.08, segment_spread=0.05):
        """
        Draw a performer: ``size`` uniform in 1 +- size_spread, segments 1 +- segment_spread.

        Parameters
        ----------
        rng : numpy.random.Generator
            The source of randomness.
        size_spread, segment_spread : float
            Half-widths of the uniform ranges (fractions).

        """
        fields = [f.name for f in dataclasses.fields(cls)]
        draws = {name: 1.0 + rng.uniform(-segment_spread, segment_spread) for name in fields}
        draws['size'] = 1.0 + rng.uniform(-size_spread, size_spread)
        return cls(**draws)


def performer_skeleton(proportions=Proportions()):
    """
    Build the rig of one performer.

    Parameters
    ----------
    proportions : Proportions
        The performer's length multipliers.

    Returns
    -------
    finger_synth.motion.bvh.Skeleton
        Vicon / MotionBuilder naming (Hips, Spine..Spine2, Neck, Head, LeftShoulder, LeftArm,
        LeftForeArm, LeftHand, LeftHandThumb1..3, LeftHandIndex1..3, ..., LeftHandPinky1..3
        with End Sites, legs to ToeBase), offsets in metres, Y up, facing +Z, T-pose rest
        with palms down.

    """
    skeleton = reference_skeleton('vicon')
    offsets = skeleton.offsets * proportions.size
    end_sites = {j: o * proportions.size for j, o in skeleton.end_sites.items()}
    for segment, names in _SEGMENTS.items():
        for name in names:
            offsets[skeleton.index(name)] *= getattr(proportions, segment)
    for j, name in enumerate(skeleton.names):
        if 'Hand' in name and name not in ('LeftHand', 'RightHand'):
            is_finger_bone = not name.endswith('1')
            factor = proportions.hand * (proportions.fingers if is_finger_bone else 1.0)
            offsets[j] *= factor
            if j in end_sites:
                end_sites[j] = end_sites[j] * proportions.hand * proportions.fingers
    # The hips stand on the floor: the leg chain sets the root height.
    legs = [skeleton.index(n) for n in ('LeftUpLeg', 'LeftLeg', 'LeftFoot', 'LeftToeBase')]
    toe = skeleton.index('LeftToeBase')
    floor_drop = -sum(offsets[j][1] for j in legs) - end_sites.get(toe, np.zeros(3))[1]
    offsets[0] = (0.0, floor_drop + 0.02 * proportions.size, 0.0)
    return dataclasses.replace(skeleton, offsets=offsets, end_sites=end_sites)
