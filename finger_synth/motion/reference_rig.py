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
A reference full-body skeleton with fingers, named as a Vicon or a Mixamo export would be.

Adult proportions in metres, Y up, facing +Z (so the performer's left is +X), rest pose a
T-pose with palms down. Used by tests and as a default rig; ``limb_scale`` and
``hand_scale`` vary the body proportions.
"""

from finger_synth.motion.bvh import Skeleton
import numpy as np

# Finger joint offsets of the LEFT hand, in the hand frame: joint 1 from the wrist, then
# joints 2, 3 and the tip, each from the one before. The right hand mirrors x.
_FINGERS = {
    'Thumb': [(0.020, -0.012, 0.025), (0.040, -0.004, 0.022), (0.030, -0.002, 0.010),
              (0.025, 0.0, 0.006)],
    'Index': [(0.090, 0.0, 0.025), (0.045, 0.0, 0.0), (0.026, 0.0, 0.0), (0.022, 0.0, 0.0)],
    'Middle': [(0.092, 0.0, 0.005), (0.050, 0.0, 0.0), (0.030, 0.0, 0.0), (0.024, 0.0, 0.0)],
    'Ring': [(0.086, 0.0, -0.014), (0.046, 0.0, 0.0), (0.028, 0.0, 0.0), (0.022, 0.0, 0.0)],
    'Pinky': [(0.076, 0.0, -0.032), (0.036, 0.0, 0.0), (0.021, 0.0, 0.0), (0.020, 0.0, 0.0)],
}


def reference_skeleton(naming='vicon', order='ZXY', limb_scale=1.0, hand_scale=1.0,
                       legs=True):
    """
    Build the reference skeleton.

    Parameters
    ----------
    naming : str
        'vicon' (Hips, LeftArm, LeftHandIndex1..3 with End Sites after joint 3) or 'mixamo'
        ('mixamorig:' prefix, fingertips as joints LeftHandIndex4 with End Sites after them).
    order : str
        Rotation channel order of every joint (intrinsic), e.g. 'ZXY'.
    limb_scale : float
        Multiplies the arm and leg bone lengths.
    hand_scale : float
        Multiplies the hand and finger bone lengths.
    legs : bool
        Include the legs (UpLeg, Leg, Foot, ToeBase).

    Returns
    -------
    Skeleton
        Offsets in metres; the root has 6 channels, every other joint 3.

    """
    if naming not in ('vicon', 'mixamo'):
        raise ValueError(f"naming must be 'vicon' or 'mixamo', got {naming!r}")
    prefix = 'mixamorig:' if naming == 'mixamo' else ''
    names, parents, offsets, end_sites = [], [], [], {}

    def add(name, parent, offset, end_site=None):
        names.append(prefix + name)
        parents.append(parent)
        offsets.append(np.asarray(offset, dtype=float))
        if end_site is not None:
            end_sites[len(names) - 1] = np.asarray(end_site, dtype=float)
        return len(names) - 1

    hips = add('Hips', -1, (0.0, 0.95 * limb_scale, 0.0))
    spine = add('Spine', hips, (0.0, 0.10, 0.0))
    spine1 = add('Spine1', spine, (0.0, 0.12, 0.0))
    spine2 = add('Spine2', spine1, (0.0, 0.12, 0.0))
    neck = add('Neck', spine2, (0.0, 0.15, 0.0))
    add('Head', neck, (0.0, 0.10, 0.0), end_site=(0.0, 0.16, 0.0))
    for side, sign in (('Left', 1.0), ('Right', -1.0)):
        clavicle = add(f'{side}Shoulder', spine2, (sign * 0.05, 0.10, 0.0))
        arm = add(f'{side}Arm', clavicle, (sign * 0.12, 0.0, 0.0))
        forearm = add(f'{side}ForeArm', arm, (sign * 0.28 * limb_scale, 0.0, 0.0))
        hand = add(f'{side}Hand', forearm, (sign * 0.26 * limb_scale, 0.0, 0.0))
        for finger, chain in _FINGERS.items():
            parent = hand
            for k, offset in enumerate(chain[:3], start=1):
                offset = np.array(offset) * hand_scale * (sign, 1.0, 1.0)
                tip = np.array(chain[3]) * hand_scale * (sign, 1.0, 1.0)
                end_site = tip if (k == 3 and naming == 'vicon') else None
                parent = add(f'{side}Hand{finger}{k}', parent, offset, end_site)
            if naming == 'mixamo':
                add(f'{side}Hand{finger}4', parent, tip, end_site=0.5 * tip)
    if legs:
        for side, sign in (('Left', 1.0), ('Right', -1.0)):
            up = add(f'{side}UpLeg', hips, (sign * 0.09, -0.05, 0.0))
            leg = add(f'{side}Leg', up, (0.0, -0.42 * limb_scale, 0.0))
            foot = add(f'{side}Foot', leg, (0.0, -0.42 * limb_scale, 0.0))
            add(f'{side}ToeBase', foot, (0.0, -0.06, 0.12), end_site=(0.0, 0.0, 0.05))
    order = order.upper()
    rot = tuple(f'{axis}rotation' for axis in order)
    channels = [('Xposition', 'Yposition', 'Zposition') + rot] + [rot] * (len(names) - 1)
    return Skeleton(names, np.array(parents), np.array(offsets), channels, end_sites)
