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
replay: play a rosbag2 into the live graph where ``ros2 bag play`` is not installed.

Usage: ``replay BAG [--rate 2.0] [--loop] [--start-offset 3.0] [--topics /tf ...]`` (all
options: ``--help``) or ROS parameters (``--ros-args -p bag:=BAG -p rate:=2.0``). Messages
are republished as the CDR bytes stored in the bag, with their recorded spacing divided by
``rate``; each topic is offered with the reliability and durability recorded in the bag
(``/tf_static`` transient-local, so late joiners still get it), ``/tf_static`` (when played)
is published first even with a start offset, and ``/clock`` carries the bag time for nodes
run with ``use_sim_time``. The timing decisions live in :mod:`finger_synth.bags.playback`.
"""

import argparse
import importlib
import sys
import threading
import time

from finger_synth.bags.playback import check_settings, offered_qos, PlaybackPlan
from finger_synth.bags.reader import bag_info, BagError, read_bag
from finger_synth.nodes.command_line import own_arguments, parameter_table
from finger_synth.nodes.parameters import declare_parameters
from finger_synth.nodes.runtime import destroyed_on_failure, run_node, StartupError
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

# name -> (default, description); launch-file tests read this table.
PARAMETERS = {
    'bag': ('', 'rosbag2 directory to play'),
    'rate': (1.0, 'playback speed factor (2.0 = twice as fast)'),
    'loop': (False, 'replay the bag again and again'),
    'start_offset': (0.0, 'seconds of bag time to skip (latched /tf_static is still sent)'),
    'clock': (True, 'publish /clock with the bag time'),
    'clock_rate': (100.0, '/clock ticks per bag second (0: only one before each message)'),
    'topics': (['', ], 'topics to play (empty: all)'),
    'delay': (0.5, 'seconds to wait after creating publishers, for discovery'),
    'wait_for_subscribers': (0.0, 'wait up to this many seconds until every played topic '
                                  'has a subscriber (0: do not wait)'),
}


def message_class(msgtype):
    """Return the rclpy message class for a type name such as ``'tf2_msgs/msg/TFMessage'``."""
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def qos_profile(offer):
    """Return the rclpy QoSProfile of an :class:`~finger_synth.bags.playback.OfferedQos`."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=offer.depth,
        reliability=(ReliabilityPolicy.RELIABLE if offer.reliable
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if offer.transient_local
                    else DurabilityPolicy.VOLATILE))


class ReplayNode(Node):
    """Publish the messages of one bag with their recorded timing."""

    def __init__(self, parameter_overrides=None):
        super().__init__('replay', parameter_overrides=parameter_overrides or [])
        with destroyed_on_failure(self):
            value = declare_parameters(self, PARAMETERS, read_only=False)
            if not value['bag']:
                raise StartupError('no bag given (positional argument or -p bag:=DIR)')
            topics = [t for t in value['topics'] if t] or None
            try:
                self.info = bag_info(value['bag'])
                check_settings(value, self.info.start_ns, self.info.end_ns)
                unknown = sorted(set(topics or ()) - set(self.info.topics))
                if unknown:
                    raise StartupError(f'{value["bag"]}: no topic {", ".join(unknown)} in the '
                                       f'bag; it has {", ".join(sorted(self.info.topics))}')
                messages = list(read_bag(value['bag'], topics))
                self.plan = PlaybackPlan(
                    messages, rate=value['rate'], start_offset=value['start_offset'],
                    loop=value['loop'], clock_rate=value['clock_rate'], clock=value['clock'])
            except (BagError, ValueError) as error:
                raise StartupError(str(error)) from None
            self.delay = float(value['delay'])
            self.wait_for_subscribers = float(value['wait_for_subscribers'])
            self._topic_publishers = {}
            for summary in self.info.topics.values():
                if topics is not None and summary.name not in topics:
                    continue
                self._topic_publishers[summary.name] = self.create_publisher(
                    message_class(summary.msgtype), summary.name,
                    qos_profile(offered_qos(summary.qos, self.plan.latched_count(summary.name))))
            # /clock as ros2 bag play offers it: reliable, volatile, small depth.
            self._clock = self.create_publisher(Clock, '/clock', 10) if value['clock'] else None
            self.published = 0
            self.get_logger().info(
                f'{value["bag"]}: {len(messages)} messages on {len(self._topic_publishers)} '
                f'topics, {self.plan.duration_s:.1f} s per pass at rate {self.plan.rate:g}'
                + (', looping' if self.plan.loop else ''))

    def _publish_clock(self, bag_ns):
        message = Clock()
        message.clock.sec, message.clock.nanosec = divmod(bag_ns, 1_000_000_000)
        self._clock.publish(message)

    def _wait_for_subscribers(self, stop):
        # Names the topics nobody took: --topics then plays only those the graph needs.
        deadline = time.monotonic() + self.wait_for_subscribers
        pubs = dict(self._topic_publishers, **({'/clock': self._clock} if self._clock else {}))
        while lonely := sorted(n for n, p in pubs.items() if not p.get_subscription_count()):
            if time.monotonic() >= deadline or stop.is_set():
                self.get_logger().warning(
                    f'no subscriber after {self.wait_for_subscribers:g} s on {", ".join(lonely)}'
                    '; playing anyway (--topics plays only the topics named)')
                return
            stop.wait(0.05)

    def _wait_for_acknowledgements(self, timeout_s=10.0):
        # Reliable messages in flight would be lost if the process left now; a subscriber
        # whose side of discovery lags (once over 2 s, loaded) acknowledges once matched.
        for publisher in self._topic_publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=timeout_s))

    def play(self, stop: threading.Event | None = None):
        """
        Run the plan to its end (forever when looping) or until ``stop`` is set.

        Returns the number of messages published.
        """
        stop = stop or threading.Event()
        if self.wait_for_subscribers > 0:
            self._wait_for_subscribers(stop)
        stop.wait(self.delay)
        start = time.monotonic()
        for event in self.plan.events():
            wait = start + event.wall_s - time.monotonic()
            if wait > 0:
                stop.wait(wait)
            if stop.is_set():
                break
            if event.message is None:
                if self._clock is not None:
                    self._publish_clock(event.bag_ns)
                continue
            self._topic_publishers[event.message.topic].publish(event.message.data)
            self.published += 1
        self._wait_for_acknowledgements()
        return self.published


def _parse_args(argv):
    parser = argparse.ArgumentParser(
        prog='replay', formatter_class=argparse.RawDescriptionHelpFormatter,
        usage='python -m finger_synth.nodes.replay BAG [options] [--ros-args -p name:=value ...]',
        description=__doc__.strip().splitlines()[0].replace('``', ''),
        epilog=f'parameters (name, default, description):\n{parameter_table(PARAMETERS)}')
    parser.add_argument('bag', nargs='?', metavar='BAG',  # nargs='?': -p bag:=BAG also works
                        help='rosbag2 directory (required, here or as -p bag:=BAG)')
    parser.add_argument('--rate', type=float, help='speed factor (default 1.0)')
    parser.add_argument('--loop', action='store_true', default=None, help='play forever')
    parser.add_argument('--start-offset', type=float, help='seconds of bag time to skip')
    parser.add_argument('--no-clock', dest='clock', action='store_false', default=None,
                        help='do not publish /clock')
    parser.add_argument('--clock-rate', type=float, help='/clock ticks per bag second')
    parser.add_argument('--topics', nargs='+', help='only these topics')
    parser.add_argument('--delay', type=float, help='seconds to wait before playing')
    parser.add_argument('--wait-for-subscribers', type=float, metavar='SECONDS',
                        help='wait until every topic has a subscriber (at most SECONDS)')
    return parser.parse_args(argv)


def main(args=None):
    """Console entry ``replay``: parse arguments, play the bag, return an exit code."""
    argv = sys.argv if args is None else args
    options = _parse_args(own_arguments(argv)[1:])
    overrides = [Parameter(name, value=getattr(options, name)) for name in PARAMETERS
                 if getattr(options, name) is not None]

    def play(node, stop):
        node.get_logger().info(node.plan.summary(node.play(stop)))

    return run_node('replay', lambda: ReplayNode(overrides), PARAMETERS, argv, run=play)


if __name__ == '__main__':
    sys.exit(main())
