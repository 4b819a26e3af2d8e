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
What the demo measured: the graph's output put back on the take's frames, and its scores.

Scores use the evaluation layer's rules (:mod:`finger_synth.evaluation.scoring`): the
estimation result is per labelled gesture (the class holding most per-frame votes of both
hands' estimated gesture labels, each hand's vote scaled by its engagement as the evaluation
scales it: :func:`finger_synth.evaluation.scoring.hand_engagement`), the finger error is the
per-frame RMS over the 40 finger joints against the take's own angles, next to the mean-pose
baseline of the training takes.
Latency is the recorder's arrival time minus the JointState's stamp, which is the bridge's
stamp of the input frame; the held-out stream is timed so that this stamp is the moment the
bridge publishes the frame, to within its timer jitter (see
:func:`finger_synth.demo.held_out.build_input`): bridge -> synthesis -> recorder, two DDS
hops and the estimator, what ``ros2 topic delay`` would show at the recorder.
"""

import dataclasses
from pathlib import Path

from finger_synth.demo.held_out import (align_outputs, latency_ms, offline_synthesis,
                                        TAKE_BODY)
from finger_synth.evaluation.baselines import MeanPoseBaseline
from finger_synth.evaluation.protocol import hand_vote_scale
from finger_synth.evaluation.scoring import (decide_class, error_summary_deg,
                                             estimation_rate, gestures_from_frame_labels,
                                             label_weights, per_frame_error_deg)
from finger_synth.motion.finger_angles import joint_names
from finger_synth.motion.sides import SIDES
import numpy as np

IDENTICAL_RAD = np.radians(0.01)  # float noise of the JSON and TF round trips is far below


@dataclasses.dataclass
class DemoResult:
    """
    The held-out take's outcome, per 30 Hz take frame (K frames).

    ``synthesized``/``truth``: side -> (K, 20) radians (synthesized NaN where no output
    arrived); ``phase``/``label``: side -> K strings from the synthesis core on the same
    frames; ``gestures``: list of (true class, estimated class, start, end);
    ``identical_share`` the share of outputs equal to the core's within 0.01 deg,
    ``identical_tracking_share`` the same over frames where both hands track (held and
    fallback frames ease over the node's own clock, so they differ a little).
    """

    take: str
    n_frames: int
    n_outputs: int
    rate_hz: float
    latency_ms: np.ndarray
    synthesized: dict
    truth: dict
    phase: dict
    label: dict
    gestures: list
    estimation_rate: float
    error_rms_deg: float
    error_p95_deg: float
    baseline_rms_deg: float
    determinism_deg: float
    identical_share: float
    identical_tracking_share: float
    classes: list

    @property
    def latency_median_ms(self):
        """Median latency, ms."""
        return float(np.median(self.latency_ms)) if len(self.latency_ms) else float('nan')

    @property
    def latency_p99_ms(self):
        """99th percentile latency, ms."""
        return (float(np.percentile(self.latency_ms, 99)) if len(self.latency_ms)
                else float('nan'))


def _share(differences):
    return (float(np.mean(np.asarray(differences) < IDENTICAL_RAD)) if len(differences)
            else float('nan'))


def _forward_fill(values, empty=''):
    out, last = [], empty
    for value in values:
        last = value if value is not None else last
        out.append(last)
    return out


def evaluate(take, held_out, records, offline, model, training_takes):
    """
    Put the recorded outputs on the take's frames and score them.

    Parameters
    ----------
    take
        the held-out Take (cropped as played).
    held_out
        HeldOutInput that was played.
    records
        JointStateRecords from the recorder, in arrival order.
    offline
        offline_synthesis result for the same stream (start_ns=0); rerun from the first
        frame the node heard when that is not the first.
    model
        the FingerModel (class list in its metadata).
    training_takes
        the takes the model was trained on (for the mean-pose baseline).

    Returns
    -------
    DemoResult

    """
    names = joint_names('left') + joint_names('right')
    positions, stamps, receive = _take_body_outputs(records, names)
    index, _ = align_outputs(stamps, positions, held_out, offline)
    heard = index[index >= 0]
    if heard.size and heard.min() > 0:
        # The node heard nothing before this frame (start-up): compare from where it started.
        offline = offline_synthesis(model, held_out, first=int(heard.min()))
    k_total = held_out.n_frames
    synth = np.full((k_total, len(names)), np.nan)
    on_take = np.zeros(len(positions), dtype=bool)
    determinism = []
    for r, j in enumerate(index):
        if j < 0:
            continue
        if offline[j] is not None:
            tracking = all(h.mode.value == 'tracking' for h in offline[j].hands.values())
            determinism.append((np.nanmax(np.abs(positions[r] - offline[j].positions)),
                                tracking))
        k = held_out.frame_index[j]
        if k >= 0:
            synth[k] = positions[r]
            on_take[r] = True
    latency = latency_ms(receive[on_take], stamps[on_take])
    span = (receive[on_take].max() - receive[on_take].min()) / 1e9 if on_take.sum() > 1 else 0
    rate = (on_take.sum() - 1) / span if span > 0 else float('nan')
    truth = np.hstack([take.fingers['left'], take.fingers['right']])[:k_total]
    frame_errors = per_frame_error_deg(synth, truth)
    rms, p95 = error_summary_deg(frame_errors)
    baseline = MeanPoseBaseline().fit(np.vstack([
        np.hstack([t.fingers['left'], t.fingers['right']]) for t in training_takes]))
    baseline_rms, _ = error_summary_deg(per_frame_error_deg(baseline.predict(k_total)[0],
                                                            truth))
    classes = list(model.metadata.get('classes') or sorted({x for x in take.labels if x}))
    phase, label, gestures = _read_out(take, held_out, offline, k_total, classes,
                                       model.feature_spec.get('rest_wrist'))
    rate_estimated = estimation_rate([g[0] for g in gestures], [g[1] for g in gestures])
    return DemoResult(
        take=take.name, n_frames=k_total, n_outputs=int(on_take.sum()), rate_hz=float(rate),
        latency_ms=latency,
        synthesized={'left': synth[:, :20], 'right': synth[:, 20:]},
        truth={'left': truth[:, :20], 'right': truth[:, 20:]},
        phase=phase, label=label, gestures=gestures, estimation_rate=rate_estimated,
        error_rms_deg=rms, error_p95_deg=p95, baseline_rms_deg=baseline_rms,
        determinism_deg=(float(np.degrees(max(d for d, _ in determinism))) if determinism
                         else float('nan')),
        identical_share=_share([d for d, _ in determinism]),
        identical_tracking_share=_share([d for d, tracking in determinism if tracking]),
        classes=classes)


def _take_body_outputs(records, names):
    """
    Return the take body's recorded outputs as arrays.

    Returns
    -------
    positions (R, N) radians in the order of ``names`` (NaN for a joint a record lacks),
    stamps (R,) and receive times (R,) int64 nanoseconds.

    """
    # The node names each body's output by its frame_id; the lead-in body is not the take.
    records = [r for r in records if r.frame_id.rpartition('_')[2] == str(TAKE_BODY)]
    positions = []
    for record in records:
        column = {n: i for i, n in enumerate(record.name)}
        positions.append([record.position[column[n]] if n in column else np.nan
                          for n in names])
    positions = np.array(positions, dtype=float).reshape(len(records), len(names))
    stamps = np.array([r.stamp_ns for r in records], dtype=np.int64)
    receive = np.array([r.receive_ns for r in records], dtype=np.int64)
    return positions, stamps, receive


def _read_out(take, held_out, offline, k_total, classes, rest_wrist=None):
    """
    Return phase and gesture of every take frame, from the core on the same frames.

    ``rest_wrist`` (dict side -> (3,), the model's training rest) scales each hand's votes by
    its engagement, as the evaluation does; without it (or without ``held_out.sensor``) the
    votes of both hands count alike.

    Returns
    -------
    phase, label : dict side -> list of k_total str ('P1'.., class; forward-filled)
    gestures : list of (true class, estimated class, start, end) per labelled gesture

    """
    per_frame = {side: [None] * k_total for side in SIDES}
    for j, result in enumerate(offline):
        k = held_out.frame_index[j]
        if k < 0 or result is None:
            continue
        for side, hand in result.hands.items():
            if hand.estimate is not None and hand.estimate.valid:
                per_frame[side][k] = (f'P{int(hand.estimate.phase) + 1}',
                                      str(hand.estimate.label))
    phase = {s: _forward_fill([v[0] if v else None for v in per_frame[s]]) for s in SIDES}
    label = {s: _forward_fill([v[1] if v else None for v in per_frame[s]]) for s in SIDES}
    take_gestures = gestures_from_frame_labels(take.name, take.labels[:k_total])
    scale = _engagement(take, held_out, k_total, take_gestures, rest_wrist)
    gestures = []
    for gesture in take_gestures:
        weights = np.zeros(len(classes))
        for side in SIDES:
            frames = [k for k in range(gesture.start, gesture.end) if per_frame[side][k]]
            if frames:
                weights += (scale[side][frames, None]
                            * label_weights([label[side][k] for k in frames], classes)).sum(0)
        estimated = decide_class(weights[None, :], classes)
        gestures.append((gesture.label, estimated, gesture.start, gesture.end))
    return phase, label, gestures


def _engagement(take, held_out, k_total, gestures, rest_wrist):
    """Return dict side -> (k_total,) vote scale per take frame (ones without a rest)."""
    if rest_wrist is None or held_out.sensor is None:
        return {side: np.ones(k_total) for side in SIDES}
    delivered = np.searchsorted(np.asarray(take.skeleton.times), held_out.sensor.times)
    inside = delivered < k_total
    scale = {}
    for side in SIDES:
        scale[side] = np.zeros(k_total)
        scale[side][delivered[inside]] = hand_vote_scale(held_out.sensor, delivered, gestures,
                                                         side, rest_wrist)[inside]
    return scale


def summary_text(result, timings, total_s, out_dir, outputs=()):
    """Return the printed summary (a few lines) of a demo run; ``outputs`` the files it wrote."""
    hits = sum(1 for true, est, _, _ in result.gestures if true == est)
    lines = [
        f'finger_synth demo: held-out take {result.take}',
        f'  frames        {result.n_frames} take frames at 30 Hz, {result.n_outputs} '
        f'JointStates on them ({100.0 * result.n_outputs / max(result.n_frames, 1):.0f} %)',
        f'  rate          {result.rate_hz:.1f} Hz output',
        f'  estimation    {hits}/{len(result.gestures)} gestures '
        f'({100.0 * result.estimation_rate:.0f} %): '
        + ', '.join(f'{true}->{est or "?"}' for true, est, _, _ in result.gestures),
        f'  finger error  {result.error_rms_deg:.1f} deg RMS (95th pct '
        f'{result.error_p95_deg:.1f}); mean-pose baseline {result.baseline_rms_deg:.1f} deg',
        f'  latency       median {result.latency_median_ms:.1f} ms, p99 '
        f'{result.latency_p99_ms:.1f} ms (bridge stamp -> recorder, over DDS)',
        f'  determinism   {100.0 * result.identical_share:.0f} % of frames equal to the core '
        f'on the same input within 0.01 deg ({100.0 * result.identical_tracking_share:.0f} % '
        f'of tracking frames), max {result.determinism_deg:.2g} deg apart',
        '  time          ' + ', '.join(f'{name} {seconds:.0f} s'
                                       for name, seconds in timings.items())
        + f'; total {total_s:.0f} s',
        f'  output        {out_dir}: ' + ', '.join(_output_names(out_dir, outputs)),
    ]
    return '\n'.join(lines)


def summary_dict(result, timings, total_s):
    """Return the summary as JSON-friendly numbers (written as summary.json)."""
    return {
        'take': result.take, 'frames': result.n_frames, 'outputs': result.n_outputs,
        'rate_hz': result.rate_hz,
        'estimation_rate': result.estimation_rate,
        'gestures': [{'true': t, 'estimated': e, 'start_frame': s, 'end_frame': f}
                     for t, e, s, f in result.gestures],
        'finger_error_rms_deg': result.error_rms_deg,
        'finger_error_p95_deg': result.error_p95_deg,
        'mean_pose_baseline_rms_deg': result.baseline_rms_deg,
        'latency_median_ms': result.latency_median_ms,
        'latency_p99_ms': result.latency_p99_ms,
        'determinism_max_deg': result.determinism_deg,
        'identical_to_core_share': result.identical_share,
        'identical_to_core_tracking_share': result.identical_tracking_share,
        'stage_seconds': dict(timings), 'total_seconds': total_s,
    }


def _output_names(out_dir, outputs):
    """Return the demo's ``outputs`` (names in ``out_dir``) as listed: folders end in /."""
    names = []
    for name in outputs:
        shown = name + '/' if (Path(out_dir) / name).is_dir() else name
        names.append(shown + ' (ros2 bag play)' if name == 'demo_bag' else shown)
    return names
