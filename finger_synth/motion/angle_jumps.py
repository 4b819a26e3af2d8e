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
Check extracted finger angles for jumps: ``python -m finger_synth.motion.angle_jumps TAKE.bvh``.

For each of the 40 finger angles of a take (both hands), prints the largest frame-to-frame
change, three times the 99th percentile of that angle's changes, and the change of the joint's
own 3-D rotation (geodesic angle) at the same frame. A decomposition that is singular
somewhere in the take's range shows as a change of tens of degrees in one frame (an abduction
flipping sign) while the joint itself barely turns. An angle is flagged ``JUMP`` when its
largest change is above three times its 99th percentile and more than twice its joint's own
rotation change (the decomposition amplifies the motion), ``fast`` when it is above three
times its 99th percentile only because the capture turns the joint that far in one frame.
Exit status 1 when a joint is flagged ``JUMP``, 2 for a take that cannot be read.
"""

import argparse
import json
from pathlib import Path
import sys

from finger_synth.motion.bvh_reader import read_bvh
from finger_synth.motion.finger_angles import finger_angles, joint_names, rest_joint_frames
from finger_synth.motion.mapping import mapping_argument, resolve_mapping
import numpy as np
from scipy.spatial.transform import Rotation

JUMP_FACTOR = 3.0
AMPLIFICATION = 2.0


def angle_jumps(angles, factor=JUMP_FACTOR):
    """
    Measure the largest frame-to-frame change of each angle against its usual changes.

    Parameters
    ----------
    angles : array_like, shape (F, D)
        Angles per frame, radians (F >= 2).
    factor : float
        A change above ``factor`` times the 99th percentile of the absolute changes counts as
        a jump.

    Returns
    -------
    largest : np.ndarray, shape (D,)
        Largest absolute change between consecutive frames, radians.
    limit : np.ndarray, shape (D,)
        ``factor`` times the 99th percentile of the absolute changes, radians.

    """
    angles = np.asarray(angles, dtype=float)
    if angles.ndim != 2 or angles.shape[0] < 2:
        raise ValueError(f'angles must have shape (F >= 2, D), got {angles.shape}')
    change = np.abs(np.diff(angles, axis=0))
    return change.max(axis=0), factor * np.percentile(change, 99, axis=0)


def joint_rotation_steps(motion, mapping, side):
    """
    Per finger angle, the change of its joint's local rotation between consecutive frames.

    Parameters
    ----------
    motion : finger_synth.motion.bvh.Motion
        The take (F >= 2 frames).
    mapping : finger_synth.motion.mapping.SkeletonMapping
        Maps the 15 finger roles of ``side``.
    side : str
        'left' or 'right'.

    Returns
    -------
    np.ndarray, shape (F - 1, 20)
        Geodesic angle between the joint's local rotations at frames t and t + 1, radians,
        columns in FINGER_JOINTS order (both angles of a two-axis joint get its joint's step).

    """
    local = motion.local_rotations()
    out = np.zeros((motion.n_frames - 1, 20))
    for k, (j, _, _) in enumerate(rest_joint_frames(motion.skeleton, mapping, side)):
        rotation = Rotation.from_quat(local[:, j])
        step = (rotation[1:] * rotation[:-1].inv()).magnitude()
        finger, joint = divmod(k, 3)
        out[:, 4 * finger + joint + 1] = step
        if joint == 0:
            out[:, 4 * finger] = step
    return out


def _parser():
    # The help shows the module text without its reST markup.
    parser = argparse.ArgumentParser(prog='python -m finger_synth.motion.angle_jumps',
                                     description=__doc__.strip().replace('``', ''),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('take', metavar='TAKE.bvh', help='BVH take with fingers')
    parser.add_argument('--skeleton', type=mapping_argument, default=None,
                        metavar='PRESET|YAML',
                        help='joint mapping: a preset (vicon, mixamo) or a YAML file '
                             '(default: detect the preset from the joint names)')
    parser.add_argument('--json', default=None, metavar='PATH',
                        help='also write the table as JSON to this file (its folder is created)')
    return parser


def _read(args):
    """Return (motion, mapping, angles (F, 40) radians) of the take; ValueError/OSError."""
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    motion = read_bvh(args.take)
    mapping = resolve_mapping(args.skeleton, motion.skeleton)
    angles = np.hstack([finger_angles(motion, mapping, side) for side in ('left', 'right')])
    if angles.shape[0] < 2:
        raise ValueError(f'{args.take}: {angles.shape[0]} frame(s), need at least 2')
    return motion, mapping, angles


def main(argv=None):
    """Print the per-joint table for one take; return 1 if a joint jumps, 2 on bad input."""
    args = _parser().parse_args(argv)
    try:
        motion, mapping, angles = _read(args)
    except (ValueError, OSError) as error:
        # BVHError and MappingError are ValueErrors naming the file and line.
        print(f'angle_jumps: error: {error}', file=sys.stderr)
        return 2
    names = joint_names('left') + joint_names('right')
    largest, limit = angle_jumps(angles)
    at = np.abs(np.diff(angles, axis=0)).argmax(axis=0)
    joint_steps = np.hstack([joint_rotation_steps(motion, mapping, side)
                             for side in ('left', 'right')])
    rows = []
    print(f'{"angle":<20} {"range deg":>17} {"max step":>9} {"3x p99":>8} {"joint step":>10}')
    for k, name in enumerate(names):
        low, high = np.degrees(angles[:, k].min()), np.degrees(angles[:, k].max())
        joint_step = joint_steps[at[k], k]
        above = bool(largest[k] > limit[k])
        jump = above and bool(largest[k] > AMPLIFICATION * joint_step)
        rows.append({'joint': name, 'min_deg': low, 'max_deg': high,
                     'max_step_deg': float(np.degrees(largest[k])),
                     'limit_deg': float(np.degrees(limit[k])),
                     'joint_step_deg': float(np.degrees(joint_step)),
                     'above_limit': above, 'jump': jump})
        flag = '  JUMP' if jump else '  fast' if above else ''
        print(f'{name:<20} {low:8.1f} {high:8.1f} {np.degrees(largest[k]):9.2f} '
              f'{np.degrees(limit[k]):8.2f} {np.degrees(joint_step):10.2f}{flag}')
    flagged = [r['joint'] for r in rows if r['jump']]
    fast = [r['joint'] for r in rows if r['above_limit'] and not r['jump']]
    print(f'{len(flagged)} of {len(names)} angles jump: {", ".join(flagged) or "none"}; '
          f'{len(fast)} above 3x p99 where the joint itself turns that far in one frame')
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as out:
            json.dump({'take': args.take, 'factor': JUMP_FACTOR, 'joints': rows}, out, indent=1)
    return 1 if flagged else 0


if __name__ == '__main__':
    sys.exit(main())
