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
Per-frame cost against model size (the paper's table 2), with two references.

For each number of segments K a synthetic model of K sub-models of ``frames_per_segment``
frame-states is fitted (:func:`finger_synth.evaluation.synthetic.make_synthetic_chains`, timed as
``train_s``), a hand stream is drawn from its own chains, and every implementation is fed the
same stream one frame at a time; each call is timed with ``time.perf_counter`` after a short
warm-up. ``fps`` is frames divided by the summed call times; ``median_ms`` and ``p99_ms`` are
over the per-frame times. The references (:mod:`finger_synth.evaluation.reference_filters`)
are skipped at a size where their predicted time (from the previous size, linear for the
literal loop, quadratic for hmmlearn's dense transitions) would exceed the time budget, or
where hmmlearn's dense S x S matrix would exceed the memory budget; each skip is listed with
its reason. Run it on one thread (the command pins BLAS threads with threadpoolctl).

Two input streams (``streams``), each its own rows (column ``stream``):

* ``'realistic'``: the hand stream walks through the model's own chains, as a live performer
  would; with the default thresholds the beam keeps a fraction of the states
  (``active_states``, the mean number of states that carry mass per timed frame);
* ``'worst'``: every state carries mass on every timed frame. The model is fitted on the same
  chains with ``reg_rel=1`` (each state's variance at least the pooled variance, so every
  state explains any input near the data centre), the input is the centre of all states' hand
  means plus seeded noise (0.01), the estimator runs exactly (``prune_threshold=0``,
  ``output_threshold=0``), and ``frames_per_segment`` frames are untimed so that mass reaches
  every state first. Shapes, and so the arithmetic per frame, equal the realistic model's.
  The references' cost does not depend on the input: they run on the realistic stream only.
"""

import sys
import time

from finger_synth.evaluation.reference_filters import FlatHMM
from finger_synth.evaluation.reference_filters import HmmlearnForwardFilter
from finger_synth.evaluation.reference_filters import LiteralForwardFilter
from finger_synth.evaluation.synthetic import make_synthetic_chains
from finger_synth.learn.estimator import FingerEstimator
from finger_synth.learn.hhmm import HierarchicalHMM
import numpy as np

IMPLEMENTATIONS = ('finger_synth', 'literal', 'hmmlearn')
STREAMS = ('realistic', 'worst')
ROW_KEYS = ('implementation', 'stream', 'segments', 'states', 'active_states', 'fps',
            'median_ms', 'p99_ms', 'train_s')
_WARMUP_FRAMES = 3
# Worst-case stream: variance floor relative to the pooled variance, and input noise.
_WORST_REG_REL = 1.0
_WORST_NOISE = 0.01


def time_per_frame(step, stream, max_seconds=None, warmup=_WARMUP_FRAMES):
    """
    Call ``step(h)`` for each row of ``stream`` and time every call.

    Parameters
    ----------
    step : callable
        Takes one (H,) hand frame.
    stream : np.ndarray, shape (T, H)
        Hand frames; the first ``warmup`` calls are not timed.
    max_seconds : float, optional
        Stop early once the timed calls add up to this, s (at least 5 kept).
    warmup : int
        Untimed calls (kept timed when the stream has no 5 frames beyond them).

    Returns
    -------
    np.ndarray, shape (n,)
        Seconds per timed call.

    """
    times = []
    spent = 0.0
    for t, h in enumerate(stream):
        start = time.perf_counter()
        step(h)
        elapsed = time.perf_counter() - start
        if t < warmup and len(stream) > warmup + 5:
            continue
        times.append(elapsed)
        spent += elapsed
        if max_seconds is not None and spent > max_seconds and len(times) >= 5:
            break
    return np.array(times)


def summarise(implementation, segments, states, frame_seconds, train_s, stream='realistic',
              active_states=None):
    """
    Return one BENCH.json row from per-frame times.

    Parameters
    ----------
    implementation : str
        ``'finger_synth'``, ``'literal'`` or ``'hmmlearn'``.
    segments : int
        K sub-models.
    states : int
        S frame-states.
    frame_seconds : array_like, shape (n,)
        Seconds per frame.
    train_s : float
        Seconds to build the model for this implementation.
    stream : str
        The input stream, one of :data:`STREAMS`.
    active_states : float, optional
        Mean states carrying mass per timed frame (default: all S).

    Returns
    -------
    dict
        Exactly the keys of :data:`ROW_KEYS`.

    """
    frame_seconds = np.asarray(frame_seconds, dtype=float)
    return {
        'implementation': implementation,
        'stream': stream,
        'segments': int(segments),
        'states': int(states),
        'active_states': float(states if active_states is None else active_states),
        'fps': float(len(frame_seconds) / frame_seconds.sum()),
        'median_ms': float(np.median(frame_seconds) * 1e3),
        'p99_ms': float(np.percentile(frame_seconds, 99) * 1e3),
        'train_s': float(train_s),
    }


def hand_stream(chains, n_hand, n_frames, seed=0):
    """
    Return (n_frames, H) hand frames that walk through randomly chosen chains.

    Each visited chain contributes its first sample of every state, so the filter sees
    input that its model explains, as a live performer's would be.
    """
    rng = np.random.default_rng(seed)
    frames = []
    while sum(len(f) for f in frames) < n_frames:
        chain = chains[int(rng.integers(len(chains)))]
        frames.append(np.array([s[0, :n_hand] for s in chain.samples]))
    return np.concatenate(frames)[:n_frames]


def worst_stream(hhmm, n_frames, seed=0):
    """
    Return (n_frames, H) hand frames at the centre of all states' hand means, plus noise.

    With a model whose states all explain the centre (``reg_rel=1``) and an exact estimator,
    every state carries mass on every frame (see the module docstring).
    """
    rng = np.random.default_rng(seed)
    n_hand = int(hhmm.n_hand_features)
    centre = hhmm.means_[:, :n_hand].mean(axis=0)
    return centre + rng.normal(scale=_WORST_NOISE, size=(n_frames, n_hand))


def _time_estimator(estimator, stream, warmup):
    """Time ``estimator.filter`` per frame; return (seconds, mean active states timed)."""
    active = []

    def step(h):
        active.append(estimator.filter(h).n_active)

    estimator.reset()
    seconds = time_per_frame(step, stream, warmup=warmup)
    return seconds, float(np.mean(active[len(active) - len(seconds):]))


def _fit(chains, n_hand, states, n_finger, **hyperparameters):
    start = time.perf_counter()
    gain_type = 'state' if states * n_finger * n_hand * 8 < 1 << 30 else 'submodel'
    hhmm = HierarchicalHMM(n_hand, gain_type=gain_type, store_covariances=False,
                           **hyperparameters).fit(chains)
    return hhmm, time.perf_counter() - start


class _Budget:
    """Predicts a reference's next cost from its last one and says whether it may run."""

    def __init__(self, exponent, seconds):
        self.exponent = exponent
        self.seconds = seconds
        self.last = None

    def allows(self, states, n_frames):
        if self.last is None:
            return True, ''
        last_states, last_frame_s = self.last
        predicted = last_frame_s * (states / last_states) ** self.exponent
        if predicted * n_frames > self.seconds:
            return False, ('predicted %.0f ms per frame x %d frames > %.0f s budget'
                           % (predicted * 1e3, n_frames, self.seconds))
        return True, ''

    def record(self, states, frame_seconds):
        self.last = (states, float(np.median(frame_seconds)))


def run_bench(segment_counts, large_segment_counts=(), frames_per_segment=20, n_hand=20,
              n_finger=20, n_frames=300, reference_frames=20, reference_seconds=15.0,
              hmmlearn_max_bytes=512 << 20, seed=0, estimator_kwargs=None,
              progress=True, streams=('realistic',)):
    """
    Measure every implementation at every size.

    Parameters
    ----------
    segment_counts, large_segment_counts
        sizes K run by all three implementations (budget permitting); by finger_synth only.
    frames_per_segment, n_hand, n_finger
        frame-states per sub-model; H hand features per frame; F finger angles.
    n_frames
        frames timed per size for finger_synth.
    reference_frames, reference_seconds
        frames timed per size for each reference; time budget per reference per size, seconds.
    hmmlearn_max_bytes
        largest dense transition matrix hmmlearn may allocate.
    seed
        RNG seed of the synthetic model and stream.
    estimator_kwargs
        passed to FingerEstimator (default: its defaults).
    progress, streams
        report each size on stderr; input streams to time finger_synth on, from :data:`STREAMS`.

    Returns
    -------
    dict ``{'rows': [...], 'skipped': [...], 'settings': {...}}``.

    """
    unknown = sorted(set(streams) - set(STREAMS))
    if unknown or not streams:
        raise ValueError('streams: expected some of %s, got %r' % (STREAMS, list(streams)))
    rows, skipped = [], []
    budgets = {'literal': _Budget(1.0, reference_seconds),
               'hmmlearn': _Budget(2.0, reference_seconds)}
    sizes = [(int(k), True) for k in segment_counts] + \
        [(int(k), False) for k in large_segment_counts]
    for segments, with_references in sizes:
        states = segments * frames_per_segment
        try:
            chains = make_synthetic_chains(segments, frames_per_segment, n_hand, n_finger,
                                           samples_per_state=4, seed=seed)
            if 'worst' in streams:
                # Fitted and timed first, then freed: one large model in memory at a time.
                rows.append(_time_worst(chains, segments, frames_per_segment, n_hand, n_finger,
                                        n_frames, seed))
                _report(progress, rows[-1])
            if 'realistic' not in streams:
                del chains
                continue
            start = time.perf_counter()
            hhmm, _ = _fit(chains, n_hand, states, n_finger)
            estimator = FingerEstimator(hhmm, **(estimator_kwargs or {}))
            train_s = time.perf_counter() - start
        except MemoryError:
            skipped.append({'implementation': 'finger_synth', 'segments': segments,
                            'reason': 'out of memory building %d states' % states})
            continue
        stream = hand_stream(chains, n_hand, n_frames + _WARMUP_FRAMES, seed=seed + 1)
        del chains
        seconds, active = _time_estimator(estimator, stream, _WARMUP_FRAMES)
        rows.append(summarise('finger_synth', segments, states, seconds, train_s,
                              active_states=active))
        _report(progress, rows[-1])
        del estimator
        if not with_references:
            continue
        _time_references(hhmm, stream, segments, train_s, budgets, rows, skipped,
                         (reference_frames, reference_seconds, hmmlearn_max_bytes), progress)
    settings = {
        'frames_per_segment': frames_per_segment, 'n_hand': n_hand, 'n_finger': n_finger,
        'frames_timed': n_frames, 'reference_frames': reference_frames,
        'reference_seconds': reference_seconds, 'seed': seed, 'streams': list(streams),
        'timing': 'one filter call per frame, perf_counter, after %d warm-up frames'
                  % _WARMUP_FRAMES,
    }
    return {'rows': rows, 'skipped': skipped, 'settings': settings}


def _time_worst(chains, segments, frames_per_segment, n_hand, n_finger, n_frames, seed):
    """Fit the worst-case model of one size, time it on its worst stream; return the row."""
    states = segments * frames_per_segment
    start = time.perf_counter()
    worst, _ = _fit(chains, n_hand, states, n_finger, reg_rel=_WORST_REG_REL)
    estimator = FingerEstimator(worst, prune_threshold=0.0, output_threshold=0.0)
    train_s = time.perf_counter() - start
    warmup = frames_per_segment + _WARMUP_FRAMES
    stream = worst_stream(worst, n_frames + warmup, seed=seed + 1)
    seconds, active = _time_estimator(estimator, stream, warmup)
    return summarise('finger_synth', segments, states, seconds, train_s, stream='worst',
                     active_states=active)


def _time_references(hhmm, stream, segments, train_s, budgets, rows, skipped, limits,
                     progress):
    """
    Time the literal and hmmlearn references on one model, within their budgets.

    Appends a row per reference timed to ``rows`` and one per reference refused to
    ``skipped``; ``limits`` is (reference_frames, reference_seconds, hmmlearn_max_bytes).
    """
    reference_frames, reference_seconds, hmmlearn_max_bytes = limits
    states = hhmm.n_states_
    flat = None
    for name in ('literal', 'hmmlearn'):
        allowed, reason = budgets[name].allows(states, reference_frames)
        if allowed and name == 'hmmlearn' and states * states * 8 > hmmlearn_max_bytes:
            allowed, reason = False, ('dense %d x %d transition matrix > %d MB'
                                      % (states, states, hmmlearn_max_bytes >> 20))
        if not allowed:
            skipped.append({'implementation': name, 'segments': segments,
                            'reason': reason})
            _report(progress, skipped[-1])
            continue
        start = time.perf_counter()
        if flat is None:
            flat = FlatHMM.from_hhmm(hhmm)
        reference = (LiteralForwardFilter if name == 'literal'
                     else HmmlearnForwardFilter)(flat)
        build_s = time.perf_counter() - start
        ref_seconds = time_per_frame(reference.filter,
                                     stream[:reference_frames + _WARMUP_FRAMES],
                                     max_seconds=reference_seconds)
        budgets[name].record(states, ref_seconds)
        rows.append(summarise(name, segments, states, ref_seconds, train_s + build_s))
        _report(progress, rows[-1])


def _report(progress, row):
    if not progress:
        return
    if 'reason' in row:
        print('bench: %s at %d segments skipped: %s'
              % (row['implementation'], row['segments'], row['reason']), file=sys.stderr)
    else:
        print('bench: %-12s %-9s %6d segments %8d states %9.1f fps %8.3f ms median'
              % (row['implementation'], row['stream'], row['segments'], row['states'],
                 row['fps'], row['median_ms']), file=sys.stderr, flush=True)


def format_table(result):
    """Return the bench result as a fixed-width text table (skips listed after it)."""
    lines = ['%-13s %-9s %9s %9s %9s %10s %10s %10s %9s' % (
        'implementation', 'stream', 'segments', 'states', 'active', 'fps', 'median_ms',
        'p99_ms', 'train_s')]
    order = {name: i for i, name in enumerate(IMPLEMENTATIONS)}
    streams = {name: i for i, name in enumerate(STREAMS)}
    for row in sorted(result['rows'], key=lambda r: (order.get(r['implementation'], 9),
                                                     streams.get(r['stream'], 9),
                                                     r['segments'])):
        lines.append('%-13s %-9s %9d %9d %9.0f %10.1f %10.3f %10.3f %9.2f' % (
            row['implementation'], row['stream'], row['segments'], row['states'],
            row['active_states'], row['fps'], row['median_ms'], row['p99_ms'],
            row['train_s']))
    for skip in result.get('skipped', []):
        lines.append('%-13s %9d   skipped: %s' % (skip['implementation'], skip['segments'],
                                                  skip['reason']))
    return '\n'.join(lines)


def linear_fit(rows, implementation='finger_synth', stream='realistic'):
    """
    Fit median_ms = a + b * states over one implementation's rows on one stream (least squares).

    Returns
    -------
    (a ms, b ms per state, worst relative residual) or None with < 3 rows.

    """
    points = [(r['states'], r['median_ms']) for r in rows
              if r['implementation'] == implementation and r.get('stream', 'realistic') == stream]
    if len(points) < 3:
        return None
    states, ms = np.array(points, dtype=float).T
    design = np.stack([np.ones_like(states), states], axis=1)
    (a, b), *_ = np.linalg.lstsq(design, ms, rcond=None)
    residual = np.max(np.abs(design @ [a, b] - ms) / ms)
    return float(a), float(b), float(residual)
