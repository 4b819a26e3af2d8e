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
The held-out take as the bridge plays it, the same frames through the core, and alignment.

- :func:`build_input` runs the take's noise-free sensor skeleton through the simulated
  sensor (seeded) and writes it as a skeleton stream file for the bridge's ``file`` source,
  after a short lead-in that lets every process of the graph discover the others before the
  take starts. The lead-in is the take's first frame held still as *another body*
  (:data:`LEAD_IN_BODY`): the synthesis node warms up on it with estimators of their own, so
  the take's body starts from a fresh estimator on its first frame, as the core does.
- :func:`offline_synthesis` feeds the very frames the bridge reads from that file, converted
  by the bridge's TF layout, to :class:`finger_synth.synthesis.synthesizer.FingerSynthesizer`
  (the synthesis node without ROS): it gives the phase and gesture of every frame and a
  determinism check of the graph's output.
- :func:`align_outputs` finds which stream frame each recorded JointState belongs to. The
  bridge stamps frames with the file's times plus one constant offset (its sensor clock
  anchor), so the pattern of stamp differences fixes the frame; a shift it leaves open
  (no dropped frame in view) is settled by the offline output.
"""

import dataclasses
from pathlib import Path

from finger_synth.sensor.simulator import SensorNoise, SimulatedSensor
from finger_synth.sensor.tf_layout import skeleton_transforms
from finger_synth.sources.file_source import read_skeleton_stream, write_skeleton_stream
from finger_synth.synthesis.gathering import StampedTransform
from finger_synth.synthesis.synthesizer import FingerSynthesizer, SynthesisConfig
import numpy as np

RATE = 30.0
LEAD_IN_S = 3.0
STAMP_TOLERANCE_NS = 500_000  # the file keeps microseconds; the bridge rounds to ns
PACING_LEAD_S = 0.015
EMPTY_TICKS = 5
TAKE_BODY = 1
LEAD_IN_BODY = 2


@dataclasses.dataclass
class HeldOutInput:
    """
    The stream the bridge plays: ``lead_in`` lines, then one line per take frame.

    The lead-in is a few empty ticks, then the still lead-in body.

    ``stream_times`` (S,) seconds as read back from ``path``; ``frame_index`` (S,) the take's
    30 Hz frame of each line (-1 for the lead-in); ``frames`` (S,) the SensorFrame the bridge
    reads for each (None for a line without a body: an empty tick or a frame the sensor
    dropped); ``n_frames`` the take's frames (after cropping). ``sensor`` is the take as the
    simulated sensor delivered it (SensorSkeleton on the take's clock, dropped frames left
    out), for what the evaluation computes from the delivered skeleton (hand engagement).
    """

    path: Path
    stream_times: np.ndarray
    frame_index: np.ndarray
    lead_in: int
    n_frames: int
    frames: list = dataclasses.field(repr=False)
    sensor: object = dataclasses.field(default=None, repr=False)

    @property
    def duration_s(self):
        """Seconds from the first to the last stream frame."""
        return float(self.stream_times[-1] - self.stream_times[0])


def crop_take(take, max_seconds):
    """Return ``take`` cut to its first ``max_seconds`` (None: unchanged)."""
    if max_seconds is None:
        return take
    n = min(len(take), int(round(max_seconds * RATE)) + 1)
    return dataclasses.replace(
        take, skeleton=take.skeleton.subset(np.arange(n)),
        fingers={side: f[:n] for side, f in take.fingers.items()}, labels=list(take.labels[:n]))


def build_input(take, path, seed=0, noise=None, lead_in_s=LEAD_IN_S):
    """
    Write the take through the simulated sensor as a skeleton stream file.

    Timing is chosen so that the bridge's stamps are the moments it publishes (to within its
    timer jitter), which makes ``arrival - stamp`` at the recorder the true latency:

    - every 30 Hz frame gets a line, a frame the simulated sensor dropped a line without
      bodies, so the bridge's playback timer ticks at exactly 30 Hz;
    - the file starts with :data:`EMPTY_TICKS` lines without bodies: the bridge's clock
      anchor (its first published frame) then falls on a steady-state tick, not on the first
      timer callback, which runs late while the node is still starting;
    - every frame with a body is written :data:`PACING_LEAD_S` before its tick, so that timer
      jitter never holds one back to the next tick. The anchor frame carries the same lead,
      so the lead cancels out of the stamps.

    Parameters
    ----------
    take
        a :class:`finger_synth.learn.takes.Take` (noise-free sensor skeleton at 30 Hz).
    path
        ``.jsonl`` file to write.
    seed
        simulated sensor seed.
    noise
        SensorNoise (None: the Kinect-like defaults).
    lead_in_s
        seconds of the first frame, held still as body :data:`LEAD_IN_BODY`, before the take.

    Returns
    -------
    HeldOutInput

    """
    sensor = SimulatedSensor(SensorNoise() if noise is None else noise, seed).apply(
        take.skeleton)
    times0 = np.asarray(take.skeleton.times, dtype=float)
    kept = dict(zip(np.round((np.asarray(sensor.times) - times0[0]) * RATE).astype(int),
                    range(len(sensor))))
    lead_in = EMPTY_TICKS + int(round(lead_in_s * RATE))
    first = take.skeleton.frame(0)
    groups = []
    for j in range(lead_in + len(take)):
        t = j / RATE - PACING_LEAD_S
        k = j - lead_in
        if j < EMPTY_TICKS:
            groups.append([])
        elif k < 0:
            groups.append([dataclasses.replace(first, time=t, body_id=LEAD_IN_BODY)])
        elif k in kept:
            groups.append([dataclasses.replace(sensor.frame(kept[k]), time=t,
                                               body_id=TAKE_BODY)])
        else:
            groups.append([])
    write_skeleton_stream(path, groups)
    read_back = read_skeleton_stream(path)
    stream_times = np.array([t for t, _ in read_back])
    frame_index = np.arange(len(read_back)) - lead_in
    frame_index[:lead_in] = -1
    return HeldOutInput(Path(path), stream_times, frame_index, lead_in, len(take),
                        [frames[0] if frames else None for _, frames in read_back], sensor)


def latency_ms(receive_ns, stamp_ns):
    """Return the latency (ms) of outputs: arrival minus stamp (see build_input)."""
    return (np.asarray(receive_ns, dtype=np.int64) - np.asarray(stamp_ns, dtype=np.int64)
            ) / 1e6


def stream_stamps_ns(stream_times, start_ns):
    """Return (S,) int stamps: ``start_ns`` + stream time, rounded as the bridge rounds."""
    return start_ns + np.round(np.asarray(stream_times) * 1e9).astype(np.int64)


def offline_synthesis(model, held_out, start_ns=0, config=None, first=0):
    """
    Run the synthesis core on the stream frames, as the node would receive them.

    Parameters
    ----------
    model
        the FingerModel.
    held_out
        HeldOutInput.
    start_ns
        stamp of stream time 0 (int, nanoseconds).
    config
        SynthesisConfig (None: the node's defaults).
    first
        stream frame to start at (the first one the node heard: the estimator's state
        depends on every frame it saw, so a comparison must start where the node did).

    Returns
    -------
    list (S,) of the take body's BodyResult or None (no output for that frame).

    """
    synthesizer = FingerSynthesizer(model, config or SynthesisConfig())
    wait_ns = int(synthesizer.config.incomplete_wait * 1e9) + 1
    stamps = stream_stamps_ns(held_out.stream_times, start_ns)
    by_stamp = {}
    for j, (frame, stamp) in enumerate(zip(held_out.frames, stamps)):
        if frame is None or j < first:
            continue
        transforms = [StampedTransform(int(stamp), parent, child, t, q)
                      for parent, child, t, q in skeleton_transforms(frame)]
        step = synthesizer.process(transforms, int(stamp))
        results = step.results or synthesizer.tick(int(stamp) + wait_ns).results
        for result in results:
            if not result.lost and result.body_id == TAKE_BODY:
                by_stamp.setdefault(result.stamp_ns, result)
    return [by_stamp.get(int(s)) for s in stamps]


def _match(grid, stamps, tolerance):
    """Return the index of ``stamps`` in sorted ``grid`` (-1 where none within tolerance)."""
    position = np.clip(np.searchsorted(grid, stamps), 1, len(grid) - 1)
    left, right = grid[position - 1], grid[position]
    nearest = np.where(np.abs(stamps - left) <= np.abs(stamps - right), position - 1, position)
    ok = np.abs(grid[nearest] - stamps) <= tolerance
    return np.where(ok, nearest, -1)


def align_outputs(stamps_ns, positions, held_out, offline=None):
    """
    Find the stream frame of every recorded output.

    Parameters
    ----------
    stamps_ns
        (R,) int header stamps of the take body's recorded JointStates, in arrival order.
    positions
        (R, N) their positions (for the tie-break against ``offline``).
    held_out
        HeldOutInput.
    offline
        optional result of :func:`offline_synthesis` (with ``start_ns=0``).

    Returns
    -------
    (index (R,) int stream frame or -1, offset_ns int: stamp of stream time 0)

    """
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    # Only the take's frames with a body are published: a dropped frame is a gap.
    playable = np.array([j for j, f in enumerate(held_out.frames)
                         if f is not None and f.body_id == TAKE_BODY], dtype=int)
    grid = stream_stamps_ns(held_out.stream_times, 0)[playable]
    if len(stamps_ns) == 0 or len(grid) < 2:
        return np.full(len(stamps_ns), -1, dtype=int), 0
    relative = stamps_ns - stamps_ns[0]
    best, candidates = -1, []
    for j0 in range(len(grid)):
        matched = int((_match(grid, grid[j0] + relative, STAMP_TOLERANCE_NS) >= 0).sum())
        if matched > best:
            best, candidates = matched, [j0]
        elif matched == best:
            candidates.append(j0)
    chosen = candidates[0]
    if offline is not None and len(candidates) > 1:
        positions = np.asarray(positions, dtype=float)

        def distance(j0):
            index = _match(grid, grid[j0] + relative, STAMP_TOLERANCE_NS)
            errors = [np.nanmean(np.abs(positions[r] - offline[playable[j]].positions))
                      for r, j in enumerate(index)
                      if j >= 0 and offline[playable[j]] is not None]
            return np.mean(errors) if errors else np.inf

        chosen = min(candidates[:50], key=distance)
    index = _match(grid, grid[chosen] + relative, STAMP_TOLERANCE_NS)
    return np.where(index >= 0, playable[np.maximum(index, 0)], -1), \
        int(stamps_ns[0] - grid[chosen])
