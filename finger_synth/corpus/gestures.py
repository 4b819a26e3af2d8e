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
The eight synthetic gesture classes: arm keyposes and finger poses (hand-designed, synthetic).

The classes are those of the protocol of Joerg et al. 2012 (attention, large, small, turn,
wipe, doubt shrug, palm presentation, ok). Their shapes here are invented to be plausible and
distinct, not measured from people.

Arm poses are given for the right arm in *body coordinates* ``(out, up, forward)``: out is
lateral away from the body's midline, so the same numbers mirror onto the left arm. Wrist
targets are relative to the shoulder joint in units of the arm's length (upper arm plus
forearm); ``elbow`` is a direction the elbow is pulled toward (it sets the swivel of the arm
about the shoulder-wrist line); ``point`` is where the hand's fingers point and ``palm`` where
the palm faces (made orthogonal to ``point``); ``clavicle`` raises the shoulder (radians).

Finger poses are 20 angles in ``FINGER_JOINTS`` order (radians; flexion positive when curling,
abduction positive away from the middle finger, thumb abduction toward the palm).

A gesture is a start pose reached at the end of the preparation, then stroke steps
``(duration s, changed fields)`` applied in turn, the last one held. ``repeat`` repeats the
steps from ``loop_from`` on, a number of times drawn from the given range. Some classes share
much of their arm path on purpose (small and ok in front of the chest; large and palm
presentation opening outward) so that recognition is not trivial.
"""

import dataclasses

import numpy as np

GESTURE_CLASSES = ('attention', 'large', 'small', 'turn', 'wipe', 'doubt_shrug',
                   'palm_presentation', 'ok')


def hand_pose(thumb, index, middle, ring, little):
    """
    Return a 20-angle finger pose, radians, FINGER_JOINTS order.

    ``thumb`` is (cmc_abd, cmc_flex, mcp, ip); each finger is (mcp_abd, mcp_flex, pip, dip).
    """
    return np.concatenate([thumb, index, middle, ring, little]).astype(float)


REST_FINGERS = hand_pose((0.35, 0.25, 0.25, 0.20), (0.02, 0.30, 0.45, 0.30),
                         (0.0, 0.38, 0.55, 0.35), (0.03, 0.45, 0.60, 0.38),
                         (0.06, 0.52, 0.62, 0.40))

FINGER_POSES = {
    # Index pointing up, the others in a fist, the thumb over the middle finger.
    'attention': hand_pose((0.55, 0.75, 0.45, 0.35), (0.02, 0.0, 0.03, 0.02),
                           (0.0, 1.35, 1.45, 0.85), (0.0, 1.40, 1.50, 0.85),
                           (0.03, 1.40, 1.45, 0.80)),
    # Wide-spread open hand, thumb out.
    'large': hand_pose((0.05, -0.30, 0.05, 0.0), (0.30, 0.02, 0.03, 0.02),
                       (0.0, 0.03, 0.03, 0.02), (0.24, 0.05, 0.05, 0.03),
                       (0.40, 0.08, 0.05, 0.03)),
    # Thumb-index pinch, the other fingers half curled.
    'small': hand_pose((0.75, 0.55, 0.30, 0.30), (0.0, 0.75, 0.75, 0.40),
                       (0.0, 0.95, 1.05, 0.60), (0.02, 1.05, 1.15, 0.65),
                       (0.05, 1.10, 1.15, 0.65)),
    # Loose curl as if turning a knob, thumb opposed.
    'turn': hand_pose((0.60, 0.20, 0.35, 0.30), (0.10, 0.65, 0.70, 0.40),
                      (0.05, 0.75, 0.80, 0.45), (0.10, 0.80, 0.85, 0.45),
                      (0.15, 0.85, 0.85, 0.45)),
    # Flat hand, fingers together, thumb alongside.
    'wipe': hand_pose((0.05, 0.35, 0.05, 0.0), (-0.03, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0),
                      (-0.02, 0.0, 0.0, 0.0), (-0.03, 0.02, 0.0, 0.0)),
    # Open relaxed palm, fingers a little curled and spread.
    'doubt_shrug': hand_pose((0.15, -0.10, 0.10, 0.05), (0.14, 0.20, 0.25, 0.15),
                             (0.02, 0.25, 0.30, 0.18), (0.12, 0.30, 0.35, 0.20),
                             (0.20, 0.35, 0.40, 0.22)),
    # Open palm offered, fingers straight and lightly spread, thumb out.
    'palm_presentation': hand_pose((0.25, -0.20, 0.05, 0.0), (0.10, 0.05, 0.06, 0.03),
                                   (0.0, 0.06, 0.08, 0.04), (0.08, 0.08, 0.10, 0.05),
                                   (0.15, 0.10, 0.12, 0.06)),
    # Thumb-index ring, the other three extended and fanned.
    'ok': hand_pose((0.70, 0.60, 0.35, 0.45), (0.05, 0.85, 0.95, 0.55),
                    (0.08, 0.12, 0.10, 0.05), (0.15, 0.18, 0.12, 0.06),
                    (0.25, 0.25, 0.15, 0.08)),
}

# Extra finger poses used inside strokes.
_PINCH_TIGHT = FINGER_POSES['small'] + hand_pose((0.1, 0.1, 0.1, 0.1), (0.0, 0.1, 0.1, 0.05),
                                                 (0, 0, 0, 0), (0, 0, 0, 0), (0, 0, 0, 0))
_LARGE_OPENING = 0.5 * (FINGER_POSES['large'] + REST_FINGERS)

REST_POSE = {'wrist': (0.12, -0.88, 0.14), 'elbow': (0.25, -0.2, -1.0),
             'point': (0.0, -1.0, 0.15), 'palm': (-1.0, 0.0, 0.1), 'clavicle': 0.0}


@dataclasses.dataclass(frozen=True)
class GestureShape:
    """
    The design of one class (right arm, body coordinates; see the module docstring).

    Attributes
    ----------
    two_handed : bool
        The left arm mirrors the right one.
    start : dict
        Arm pose at the end of the preparation (every field of ``REST_POSE``).
    stroke : tuple of (float, dict)
        Steps: duration in seconds (before tempo scaling) and the fields that change; a
        ``fingers`` field changes the finger pose, ``head`` (rotation vector, radians) tilts
        the head.
    loop_from : int
        First step of the repeated part of the stroke.
    repeat : tuple of (int, int)
        Inclusive range of the number of times the steps from ``loop_from`` are played.
    fingers : np.ndarray, shape (20,)
        The class's finger pose, reached during the preparation.

    """

    two_handed: bool
    start: dict
    stroke: tuple
    fingers: np.ndarray
    loop_from: int = 0
    repeat: tuple = (1, 1)


SHAPES = {
    'attention': GestureShape(
        two_handed=False,
        start={'wrist': (0.30, 0.02, 0.38), 'elbow': (0.7, -0.7, -0.3),
               'point': (0.05, 1.0, 0.1), 'palm': (0.0, 0.1, 1.0), 'clavicle': 0.06},
        stroke=((0.25, {'wrist': (0.30, 0.15, 0.46)}), (0.30, {'wrist': (0.30, 0.09, 0.42)})),
        fingers=FINGER_POSES['attention']),
    'large': GestureShape(
        two_handed=True,
        start={'wrist': (0.10, -0.35, 0.50), 'elbow': (0.5, -0.5, -0.7),
               'point': (-0.2, 0.2, 1.0), 'palm': (-1.0, 0.0, 0.1), 'clavicle': 0.03,
               'fingers': _LARGE_OPENING},
        stroke=((0.55, {'wrist': (0.78, -0.12, 0.38), 'elbow': (0.6, -0.5, -0.6),
                        'point': (0.5, 0.2, 0.85), 'palm': (-0.3, 0.1, 0.95),
                        'fingers': FINGER_POSES['large']}),
                (0.25, {'wrist': (0.82, -0.10, 0.36)})),
        fingers=FINGER_POSES['large']),
    'small': GestureShape(
        two_handed=False,
        start={'wrist': (0.02, -0.36, 0.55), 'elbow': (0.3, -0.6, -0.8),
               'point': (-0.35, 0.5, 0.8), 'palm': (-0.8, -0.4, 0.2), 'clavicle': 0.0},
        stroke=((0.18, {'wrist': (0.02, -0.42, 0.57), 'fingers': _PINCH_TIGHT}),
                (0.18, {'wrist': (0.02, -0.36, 0.55), 'fingers': FINGER_POSES['small']})),
        loop_from=0, repeat=(2, 3),
        fingers=FINGER_POSES['small']),
    'turn': GestureShape(
        two_handed=False,
        start={'wrist': (0.15, -0.36, 0.55), 'elbow': (0.35, -0.6, -0.8),
               'point': (0.0, 0.0, 1.0), 'palm': (0.0, -1.0, 0.0), 'clavicle': 0.0},
        stroke=((0.30, {'wrist': (0.19, -0.32, 0.56), 'palm': (-0.5, 0.85, 0.0)}),
                (0.30, {'wrist': (0.15, -0.36, 0.55), 'palm': (0.0, -1.0, 0.0)})),
        loop_from=0, repeat=(1, 2),
        fingers=FINGER_POSES['turn']),
    'wipe': GestureShape(
        two_handed=False,
        start={'wrist': (-0.08, -0.45, 0.55), 'elbow': (0.4, -0.5, -0.8),
               'point': (0.1, 0.0, 1.0), 'palm': (0.0, -1.0, 0.0), 'clavicle': 0.0},
        stroke=((0.35, {'wrist': (0.55, -0.46, 0.45), 'point': (0.5, 0.0, 0.85)}),
                (0.30, {'wrist': (-0.05, -0.45, 0.55), 'point': (0.1, 0.0, 1.0)}),
                (0.35, {'wrist': (0.55, -0.46, 0.45), 'point': (0.5, 0.0, 0.85)})),
        loop_from=1, repeat=(0, 1),
        fingers=FINGER_POSES['wipe']),
    'doubt_shrug': GestureShape(
        two_handed=True,
        start={'wrist': (0.38, -0.58, 0.30), 'elbow': (0.2, -1.0, -0.35),
               'point': (0.6, 0.05, 0.8), 'palm': (0.15, 1.0, 0.0), 'clavicle': 0.05},
        stroke=((0.35, {'wrist': (0.50, -0.48, 0.32), 'clavicle': 0.24,
                        'palm': (0.3, 1.0, 0.0), 'head': (0.0, 0.0, 0.15)}),
                (0.30, {'wrist': (0.48, -0.50, 0.31), 'clavicle': 0.20})),
        fingers=FINGER_POSES['doubt_shrug']),
    'palm_presentation': GestureShape(
        two_handed=True,
        # Starts where large starts; the stroke opens less wide, lower and more forward.
        start={'wrist': (0.10, -0.40, 0.48), 'elbow': (0.4, -0.6, -0.7),
               'point': (-0.1, 0.1, 1.0), 'palm': (-0.8, 0.5, 0.0), 'clavicle': 0.02},
        stroke=((0.50, {'wrist': (0.46, -0.32, 0.60), 'point': (0.45, 0.05, 0.9),
                        'palm': (0.0, 1.0, 0.15)}),
                (0.25, {'wrist': (0.48, -0.33, 0.58)})),
        fingers=FINGER_POSES['palm_presentation']),
    'ok': GestureShape(
        two_handed=False,
        start={'wrist': (0.06, -0.28, 0.52), 'elbow': (0.35, -0.6, -0.7),
               'point': (-0.15, 0.8, 0.5), 'palm': (-0.35, -0.3, 0.9), 'clavicle': 0.0},
        stroke=((0.22, {'wrist': (0.06, -0.25, 0.60)}), (0.28, {'wrist': (0.06, -0.27, 0.56)})),
        fingers=FINGER_POSES['ok']),
}


def stroke_steps(shape, rng):
    """Return the stroke steps of one performance of ``shape``, repeats drawn from ``rng``."""
    head, loop = list(shape.stroke[:shape.loop_from]), list(shape.stroke[shape.loop_from:])
    count = int(rng.integers(shape.repeat[0], shape.repeat[1] + 1))
    steps = head + loop * count
    if not steps:
        steps = list(shape.stroke[:1])
    return steps
