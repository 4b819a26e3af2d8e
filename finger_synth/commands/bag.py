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

"""``python -m finger_synth bag``: record a BVH take through the simulated sensor as a rosbag2."""

from pathlib import Path

from finger_synth.commands.outputs import (fail, finite_float, int_at_least, prepare_outputs,
                                           skeleton_spec)

# Heavy modules are imported in run(), so that ``--help`` stays fast.
STORAGES = ('mcap', 'sqlite3')
DEFAULT_START_STAMP_S = 1_767_225_600.0  # 2026-01-01T00:00:00Z, as finger_synth.bags.take

HELP = 'record a BVH take through the simulated sensor as a rosbag2 (TF, markers, ground truth)'


def add_arguments(parser):
    """Add the bag command's options to ``parser``."""
    parser.add_argument('--take', required=True, metavar='BVH', help='mocap take to record')
    parser.add_argument('--out', required=True, metavar='BAG_DIR',
                        help='bag directory to create (must not exist; its parent folder is '
                             'created)')
    parser.add_argument('--storage', choices=sorted(STORAGES), default='mcap',
                        help='rosbag2 storage plugin (default: mcap)')
    parser.add_argument('--scale', type=finite_float(0, inclusive=False), default=None,
                        help='BVH unit scale, e.g. 0.01 for centimetres (default: detect)')
    parser.add_argument('--mapping', type=skeleton_spec, default=None,
                        help="skeleton mapping: preset ('vicon', 'mixamo') or YAML file "
                             '(default: detect)')
    parser.add_argument('--seed', type=int_at_least(0), default=0,
                        help='seed of the simulated sensor noise (default 0)')
    parser.add_argument('--no-noise', action='store_true',
                        help='a perfect sensor: no noise, no dropouts')
    parser.add_argument('--sensor-frame', default='kinect_sensor',
                        help='parent frame of the skeleton frames (default: kinect_sensor)')
    parser.add_argument('--start-stamp', type=finite_float(0),
                        default=DEFAULT_START_STAMP_S, metavar='SECONDS',
                        help='stamp of the first frame, seconds since 1970 up to 2038-01-19 '
                             '(default: 2026-01-01T00:00:00Z)')


def run(args):
    """Record the take; print what the bag holds; return 0, or 2 with a message on error."""
    from finger_synth.bags.reader import bag_info
    from finger_synth.bags.take import record_take
    from finger_synth.sensor.simulator import SensorNoise
    try:
        if Path(args.out).exists():
            raise ValueError(f'{args.out}: exists already (the bag directory must be new)')
        prepare_outputs(folders=(Path(args.out).parent,))
        recorded = record_take(
            args.take, args.out, storage=args.storage, scale=args.scale, mapping=args.mapping,
            noise=SensorNoise.none() if args.no_noise else None, seed=args.seed,
            sensor_frame=args.sensor_frame, start_stamp_ns=int(round(args.start_stamp * 1e9)))
        info = bag_info(recorded.path)
    except (OSError, ValueError) as error:
        # BVHError, MappingError and BagError are ValueErrors naming the file.
        return fail('bag', error)
    print(f'{info.path} ({info.storage}, rosbag2 format {info.version}): '
          f'{info.message_count} messages from {recorded.sensor_frames} sensor and '
          f'{recorded.truth_frames} ground-truth frames, '
          f'{(info.end_ns - info.start_ns) / 1e9:.2f} s')
    for topic in info.topics.values():
        durability = topic.qos[0].durability.name.lower() if topic.qos else '?'
        print(f'  {topic.name:<36} {topic.msgtype:<34} {topic.count:>6}  {durability}')
    return 0
