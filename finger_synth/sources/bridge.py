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
The bridge node's decisions without ROS: parameters, source choice, stamps, bodies held.

:data:`PARAMETERS` is the kinect_bridge table ``{name: (default, description)}`` (the
launch-file tests and ``config/kinect_bridge.yaml`` are checked against it);
:func:`start_source` turns its values into a running source (:func:`check_parameters`,
:func:`make_source`); :class:`FrameStamper` decides each frame's ROS stamp (``time_mode``,
the source's ``time_base``, :class:`SensorClock`); :func:`group_by_time` splits a poll into
sensor frames of at most ``max_bodies`` bodies; :class:`RateGate` paces the markers;
:class:`BodyRegistry` says when a body's per-body state (cached messages) can be freed: after
``timeout`` seconds unseen, or as the least recently seen when more than ``max_held`` bodies
are held.
"""

import collections
import math

from finger_synth.sources.azure_kinect import AzureKinectSource, DEPTH_FRAME
from finger_synth.sources.base import SourceError
from finger_synth.sources.file_source import FileSource
from finger_synth.sources.json_stream import DEFAULT_PORT as JSON_PORT, JsonStreamSource
from finger_synth.sources.network import LOOPBACK
from finger_synth.sources.osc import DEFAULT_PORT as OSC_PORT, OscSource
from finger_synth.sources.simulated import SimulatedSource

SOURCES = ('simulated', 'file', 'osc', 'json_stream', 'azure_kinect')
TIME_MODES = ('sensor', 'receipt')
# Paced sources are polled this many times per frame period, so that a frame leaves at most
# a quarter period after it is due.
POLLS_PER_FRAME = 4
BODY_TIMEOUT_S = 2.0  # a body unseen this long has its cached messages freed
MAX_HELD_BODIES = 64  # most bodies whose cached messages are kept at once

PARAMETERS = {
    'source': ('simulated', 'skeleton source: ' + ', '.join(SOURCES)),
    'sensor_frame': ('kinect_sensor', 'TF frame the skeleton is published under (REP 103)'),
    'frame_prefix': ('', 'prefix of the joint frames <prefix><snake_joint>_<body_id>'),
    'mount_parent_frame': ('world', "parent of the sensor mount on /tf_static ('': none)"),
    'mount_xyz': ([0.0, 0.0, 1.0], 'sensor position in mount_parent_frame, m'),
    'mount_rpy': ([0.0, 0.0, 0.0], 'sensor roll, pitch, yaw in mount_parent_frame, rad'),
    'hand_body_ids': ([1], 'bodies whose hand URDF attachment (body_<id>/...) is published'),
    'time_mode': ('sensor', "stamps: 'sensor' (source clock, anchored) or 'receipt' (now)"),
    'max_clock_offset': (0.5, 're-anchor the sensor clock when it is this far from now, s'),
    'max_bodies': (6, 'most bodies published per sensor frame'),
    'publish_markers': (True, 'publish the skeleton MarkerArray'),
    'marker_rate': (10.0, 'most MarkerArrays per second (RViz needs no more), Hz'),
    'marker_topic': ('skeleton_markers', 'visualization_msgs/MarkerArray output'),
    'tracking_topic': ('body_tracking', 'diagnostic_msgs/DiagnosticArray joint tracking states'),
    'host': (LOOPBACK, "osc/json_stream bind address ('0.0.0.0' to accept a remote host)"),
    'port': (0, f'osc/json_stream port (0: osc {OSC_PORT}, json_stream {JSON_PORT})'),
    'protocol': ('udp', "json_stream transport: 'udp' or 'tcp'"),
    'file_path': ('', 'file source: skeleton stream (.jsonl)'),
    'bvh_path': ('corpus:rep01', 'simulated source: BVH file, or corpus:<take> (made in memory)'),
    'bvh_scale': (1.0, 'simulated source: BVH unit scale (0.01 for centimetres)'),
    'mapping': ('auto', "simulated source: mapping preset, YAML file or 'auto' (detect)"),
    'sim_rate': (30.0, 'simulated source: sensor rate, Hz'),
    'sim_noise': (True, 'simulated source: Kinect-like noise and dropouts'),
    'sim_seed': (0, 'simulated source: noise seed'),
    'sim_bodies': (1, 'simulated source: number of performers'),
    'loop': (True, 'file/simulated sources: start again at the end'),
    'speed': (1.0, 'file/simulated sources: playback speed factor'),
    'azure_topic': ('body_tracking_data', 'azure_kinect source: the driver MarkerArray'),
    'azure_frame': (DEPTH_FRAME, "azure_kinect source: expected marker frame ('': any)"),
    'warn_period': (5.0, 'dropped-input warnings are summarised this often, s'),
}


def check_parameters(v: dict) -> None:
    """Raise SourceError naming the first bridge parameter value that cannot work."""
    if v['source'] not in SOURCES:
        raise SourceError(f"parameter source: {v['source']!r} is not one of {SOURCES}")
    if v['time_mode'] not in TIME_MODES:
        raise SourceError(f"parameter time_mode: {v['time_mode']!r} is not one of "
                          f'{TIME_MODES}')
    for name in ('mount_xyz', 'mount_rpy'):
        if len(v[name]) != 3 or not all(math.isfinite(x) for x in v[name]):
            raise SourceError(f'parameter {name}: expected 3 finite numbers, got '
                              f'{list(v[name])}')
    if not v['sensor_frame']:
        raise SourceError('parameter sensor_frame is empty')
    if not v['marker_rate'] > 0:
        raise SourceError(f"parameter marker_rate must be > 0 Hz, got {v['marker_rate']}")
    if v['max_bodies'] < 1:
        raise SourceError(f"parameter max_bodies must be >= 1, got {v['max_bodies']}")
    # nan and negatives passed: the clock re-anchored every frame, warnings went unthrottled,
    # a zero scale collapsed the take, a negative id named a frame no reader takes.
    for name in ('max_clock_offset', 'bvh_scale'):
        if not 0 < v[name] < math.inf:
            raise SourceError(f'parameter {name} must be a finite number > 0, got {v[name]}')
    if not 0 <= v['warn_period'] < math.inf:
        raise SourceError('parameter warn_period must be a finite number >= 0 s, got '
                          f"{v['warn_period']}")
    if any(b < 0 for b in v['hand_body_ids']):
        raise SourceError('parameter hand_body_ids must be ids >= 0, got '
                          f"{list(v['hand_body_ids'])}")


def make_source(v: dict, warn=None, provide_take=None):
    """
    Build (not start) the source the bridge parameters ``v`` ask for.

    Parameters
    ----------
    v
        ``{name: value}`` of every entry of :data:`PARAMETERS`.
    warn
        logger callable the source reports dropped input to (throttled).
    provide_take
        ``provide_take(bvh_path or None, mapping or None, scale)`` returns the simulated
        source's motion provider (the bridge passes
        :func:`finger_synth.corpus.generator.take_provider`; sources do not import corpus).

    Raises
    ------
    SourceError
        a source option that cannot work, naming the source.

    """
    kind = v['source']
    try:
        if kind == 'simulated':
            if provide_take is None:
                raise SourceError('no take provider given for the simulated source')
            mapping = None if v['mapping'] in ('', 'auto') else v['mapping']
            take = provide_take(v['bvh_path'] or None, mapping, v['bvh_scale'])
            return SimulatedSource(take, rate=v['sim_rate'], noise=v['sim_noise'],
                                   seed=v['sim_seed'], bodies=v['sim_bodies'], loop=v['loop'],
                                   speed=v['speed'])
        if kind == 'file':
            if not v['file_path']:
                raise SourceError('parameter file_path is empty')
            return FileSource(v['file_path'], loop=v['loop'], speed=v['speed'])
        if kind == 'osc':
            return OscSource(v['host'], v['port'] or OSC_PORT, max_bodies=v['max_bodies'],
                             warn=warn, throttle_period=v['warn_period'])
        if kind == 'json_stream':
            return JsonStreamSource(v['protocol'], v['host'], v['port'] or JSON_PORT,
                                    warn=warn, throttle_period=v['warn_period'])
        return AzureKinectSource(v['max_bodies'], v['azure_frame'], warn=warn,
                                 throttle_period=v['warn_period'])
    except SourceError as error:
        raise SourceError(f"source '{kind}': {error}") from None


def start_source(v: dict, warn=None, provide_take=None):
    """
    Check the bridge parameters ``v``, build their source and start it; return it.

    ``warn`` and ``provide_take`` as in :func:`make_source`.

    Raises
    ------
    SourceError
        a bad parameter (:func:`check_parameters`), a source option that cannot work, or a
        source that cannot start (unreadable file, port in use), naming the source.

    """
    check_parameters(v)
    source = make_source(v, warn, provide_take)
    try:
        source.start()
    except SourceError as error:
        raise SourceError(f"source '{v['source']}' cannot start: {error}") from None
    return source


def poll_period(source, kind: str) -> float:
    """Seconds between two polls of ``source`` (paced sources several times a frame)."""
    if kind in ('simulated', 'file'):
        return source.period / POLLS_PER_FRAME
    return source.period


def listening_address(source, kind: str):
    """
    Say where a network source listens.

    Returns
    -------
    (str, bool)
        ``' on host:port'`` for the osc and json_stream sources ('' for the others), and
        whether that address is reachable from other hosts (not loopback).

    """
    if kind not in ('osc', 'json_stream'):
        return '', False
    host, port = source.address
    return f' on {host}:{port}', host != LOOPBACK


SETTLE_STEP_S = 0.001  # an earlier arrival lowers a settling anchor when by more than this


class SensorClock:
    """
    Map a source's own clock onto ROS time, keeping its frame spacing.

    The anchor is the offset ``now - sensor_time`` of the earliest-arriving frame of the first
    ``settle`` seconds after it is set, where that frame came more than
    :data:`SETTLE_STEP_S` earlier than the anchor said: a first frame that happened to arrive
    late (a busy machine, a timer starting up) would otherwise stamp every later frame that
    much late, while arrival jitter of microseconds leaves the spacing exact. Lowering the
    offset to a frame's own receipt keeps stamps increasing, since every earlier stamp is at
    most its own receipt time.

    Parameters
    ----------
    max_offset
        Re-anchor when the mapped time is further than this from now, s.
    settle
        Seconds of sensor time after an anchor during which an earlier arrival lowers it.

    """

    def __init__(self, max_offset: float = 0.5, settle: float = 1.0):
        self.max_offset = float(max_offset)
        self.settle = float(settle)
        self.offset = None
        self.anchored_at = None
        self.last = None
        self.anchors = 0

    def stamp(self, sensor_time: float, now: float) -> float:
        """Return the ROS time (s) of a frame taken at ``sensor_time`` and received ``now``."""
        if not math.isfinite(sensor_time):
            return now
        if (self.offset is None or (self.last is not None and sensor_time < self.last)
                or abs(sensor_time + self.offset - now) > self.max_offset):
            self.offset = now - sensor_time
            self.anchored_at = sensor_time
            self.anchors += 1
        elif (sensor_time - self.anchored_at <= self.settle
                and now - sensor_time < self.offset - SETTLE_STEP_S):
            self.offset = now - sensor_time
        self.last = sensor_time
        return sensor_time + self.offset


class FrameStamper:
    """
    The ROS stamp of a frame: now, the source's ROS time, or its anchored sensor clock.

    Parameters
    ----------
    time_mode
        ``'sensor'`` (the source's clock where it has one) or ``'receipt'`` (now).
    time_base
        the source's :attr:`~finger_synth.sources.base.SkeletonSource.time_base`.
    max_offset
        the :class:`SensorClock`'s re-anchoring distance, s.

    """

    def __init__(self, time_mode: str, time_base: str, max_offset: float = 0.5):
        self.time_mode = time_mode
        self.time_base = time_base
        self.clock = SensorClock(max_offset)

    def stamp(self, sensor_time: float, now: float) -> float:
        """Return the ROS time, s, of a frame of source time ``sensor_time`` polled at ``now``."""
        if self.time_mode == 'receipt' or self.time_base == 'none':
            return now
        if self.time_base == 'ros':
            return sensor_time if math.isfinite(sensor_time) else now
        return self.clock.stamp(sensor_time, now)


def group_by_time(frames, max_bodies: int, left_out=None) -> list:
    """
    Split polled frames into sensor frames: ``[(time, [frame, ...]), ...]`` in poll order.

    Each group holds at most ``max_bodies`` bodies (the first ones polled); ``left_out(text)``,
    when given, is told of each body beyond them (the bridge's drop warning; they went
    unpublished without a word). Frames with a NaN time (sources without a clock) form one
    group each, as NaN equals nothing.
    """
    groups = {}
    for frame in frames:
        bodies = groups.setdefault(frame.time, [])
        if len(bodies) < max_bodies:
            bodies.append(frame)
        elif left_out is not None:
            left_out(f'body {frame.body_id}: more than max_bodies {max_bodies} bodies in one '
                     'sensor frame: left out')
    return list(groups.items())


class BodyRegistry:
    """
    Which bodies' per-body state to keep: the recently seen ones, at most ``max_held``.

    Parameters
    ----------
    timeout
        a body unseen this long (s) is forgotten.
    max_held
        most bodies held; a new one beyond it evicts the least recently seen.

    """

    def __init__(self, timeout: float = BODY_TIMEOUT_S, max_held: int = MAX_HELD_BODIES):
        if not timeout > 0 or max_held < 1:
            raise SourceError(f'body timeout must be > 0 s and max_held >= 1, got {timeout}, '
                              f'{max_held}')
        self.timeout = float(timeout)
        self.max_held = int(max_held)
        self._seen = collections.OrderedDict()  # body id -> last seen, oldest first

    def __len__(self) -> int:
        """Return how many bodies are held."""
        return len(self._seen)

    def seen(self, body_id: int, now: float) -> list:
        """Note ``body_id`` seen at ``now`` (s); return the ids to forget to stay in bound."""
        self._seen[body_id] = now
        self._seen.move_to_end(body_id)
        evicted = []
        while len(self._seen) > self.max_held:
            evicted.append(self._seen.popitem(last=False)[0])
        return evicted

    def expire(self, now: float) -> list:
        """Return (and forget) the ids of bodies unseen for ``timeout`` s at ``now``."""
        lost = [b for b, t in self._seen.items() if now - t >= self.timeout]
        for body_id in lost:
            del self._seen[body_id]
        return lost


class RateGate:
    """
    Let an event through at most ``rate`` times a second (the bridge's MarkerArrays).

    A clock that runs backwards opens the gate again.
    """

    def __init__(self, rate: float):
        if not rate > 0:
            raise SourceError(f'rate must be > 0 Hz, got {rate}')
        self.period = 1.0 / float(rate)
        self._last = None

    def due(self, now: float) -> bool:
        """Return True (and note ``now``, s) when the event may happen now."""
        if self._last is not None and 0.0 <= now - self._last < self.period:
            return False
        self._last = now
        return True
