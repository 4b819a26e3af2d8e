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
The ``simulated`` source: a BVH take seen by the simulated Kinect, looping in real time.

The take is resampled to the sensor rate, projected onto the Kinect v2 layout and degraded by
:class:`~finger_synth.sensor.simulator.SimulatedSensor` (the same code as training and the
evaluation), then replayed at its own pace. Several bodies (for load tests) are copies of the
take, side by side ``body_spacing`` metres apart across the sensor's view, each started at
another point of the take and with its own noise seed; body ids are 1..``bodies``. Frame
times are the take's clock, continuing across loops.
"""

from pathlib import Path

from finger_synth.motion.bvh import BVHError, read_bvh
from finger_synth.motion.mapping import MappingError, resolve_mapping
from finger_synth.sensor.kinect import SensorSkeleton
from finger_synth.sensor.simulator import KINECT_RATE, SensorNoise, simulate_take
from finger_synth.sources.base import PacedPlayback, SkeletonSource, SourceError

import numpy as np

MAX_BODIES = 16


def simulated_groups(skeletons: list[SensorSkeleton], rate: float
                     ) -> list[tuple[float, list]]:
    """
    Merge per-body skeletons on a common frame grid into ``(time, [SensorFrame])`` groups.

    Parameters
    ----------
    skeletons
        One SensorSkeleton per body (dropped frames missing), times on a ``1/rate`` grid.
    rate
        Frame rate, Hz.

    Returns
    -------
    list of (time_s, frames)
        One group per grid slot where at least one body has a frame, in time order.

    """
    slots = {}
    for skeleton in skeletons:
        for frame in skeleton:
            slots.setdefault(int(round(frame.time * rate)), []).append(frame)
    return [(k / rate, slots[k]) for k in sorted(slots)]


CORPUS_PREFIX = 'corpus:'
DEFAULT_TAKE = CORPUS_PREFIX + 'rep01'


def corpus_take(name: str = 'rep01'):
    """
    Return one take of the default synthetic corpus (seed 0, 120 fps), made in memory.

    Raises
    ------
    SourceError
        ``name`` is not a take of the default corpus (``rep01``.. ``rep08``, ``free01``..).

    """
    # Imported here: the corpus generator is only needed when no BVH file is given.
    from finger_synth.corpus.generator import default_takes, generate_take

    specs = {spec.name: spec for spec in default_takes()}
    if name not in specs:
        raise SourceError(f'{CORPUS_PREFIX}{name}: no such take in the default corpus '
                          f'({", ".join(specs)})')
    motion, _, _ = generate_take(specs[name], seed=0)
    return motion


class SimulatedSource(SkeletonSource):
    """
    Loop a BVH take through the simulated Kinect v2.

    Parameters
    ----------
    bvh_path
        The take (any rate; Vicon or Mixamo naming, or a mapping YAML via ``mapping``);
        ``'corpus:<take>'`` plays that take of the default synthetic corpus (seed 0), made in
        memory; None or '' means ``'corpus:rep01'``.
    mapping
        Mapping spec for :func:`~finger_synth.motion.mapping.resolve_mapping` (None detects).
    scale
        BVH unit scale (0.01 for centimetre files).
    rate
        Sensor rate, Hz.
    noise
        True for the default Kinect-like noise and dropouts, False for a perfect sensor.
    seed
        Noise seed (body i uses ``seed + i``).
    bodies
        Number of simulated performers (1..16).
    body_spacing
        Lateral distance between performers, metres.
    loop
        Start again at the end.
    speed
        Playback speed factor.

    """

    def __init__(self, bvh_path, mapping=None, scale: float = 1.0, rate: float = KINECT_RATE,
                 noise: bool = True, seed: int = 0, bodies: int = 1, body_spacing: float = 0.8,
                 loop: bool = True, speed: float = 1.0, warn=None):
        super().__init__(warn)
        if not 1 <= int(bodies) <= MAX_BODIES:
            raise SourceError(f'bodies must be in [1, {MAX_BODIES}], got {bodies}')
        if not rate > 0:
            raise SourceError(f'rate must be > 0 Hz, got {rate}')
        bvh_path = str(bvh_path) if bvh_path else DEFAULT_TAKE
        self.corpus_name = (bvh_path[len(CORPUS_PREFIX):] if bvh_path.startswith(CORPUS_PREFIX)
                            else None)
        self.bvh_path = None if self.corpus_name else Path(bvh_path)
        self.mapping = mapping
        self.scale = float(scale)
        self.rate = float(rate)
        self.noise = SensorNoise() if noise else SensorNoise.none()
        self.seed = int(seed)
        self.bodies = int(bodies)
        self.body_spacing = float(body_spacing)
        self.loop = loop
        self.speed = speed
        self.skeletons = []
        self._playback = None

    def start(self) -> None:
        """Read, project and degrade the take (SourceError naming the file on failure)."""
        if self.corpus_name is not None:
            motion = corpus_take(self.corpus_name)
            mapping = resolve_mapping('vicon', motion.skeleton)
        else:
            try:
                motion = read_bvh(self.bvh_path, scale=self.scale)
                mapping = resolve_mapping(self.mapping or None, motion.skeleton)
            except (OSError, BVHError, MappingError) as error:
                raise SourceError(f'{self.bvh_path}: {error}') from None
        self.skeletons = [self._body(motion, mapping, i) for i in range(self.bodies)]
        groups = simulated_groups(self.skeletons, self.rate)
        self._playback = PacedPlayback(groups, loop=self.loop, speed=self.speed)
        self.period = self._playback.period

    def _body(self, motion, mapping, i: int) -> SensorSkeleton:
        skeleton = simulate_take(motion, mapping, self.noise, seed=self.seed + i,
                                 rate=self.rate)
        n = len(skeleton)
        if self.bodies == 1 or n == 0:
            return skeleton
        # Start each copy elsewhere in the take, so the performers do not move in step.
        shift = (i * n) // self.bodies
        order = np.roll(np.arange(n), -shift)
        positions = skeleton.positions[order].copy()
        # Camera x points to the sensor's left: spread the performers along it.
        positions[..., 0] += (i - (self.bodies - 1) / 2.0) * self.body_spacing
        return SensorSkeleton(skeleton.times, positions, skeleton.orientations[order],
                              skeleton.tracking[order], body_id=i + 1)

    def poll(self) -> list:
        """Return the frames due by now."""
        if self._playback is None:
            raise SourceError('SimulatedSource.poll() before start()')
        return self._playback.poll()
