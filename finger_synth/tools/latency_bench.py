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

r"""
Latency benchmark of finger_synth_node: TF in, JointState out, over DDS, at 30 Hz.

Starts the synthesis node as its own process, publishes ``/tf`` for 1..N bodies from this
process at the sensor rate (one TFMessage per frame holding every body, as the bridge does, or
with ``--tf-layout body`` one per body and frame, as some other publishers do; stamped with
now()), and receives ``/finger_joint_states``. Latency is receive time minus the header
stamp the node echoes: DDS both ways plus gathering, features, estimator and publishing. The
probe (:mod:`finger_synth.nodes.latency_probe`, the ROS side of this bench) sends
pre-serialised messages stamped in place and reads the answers' headers from their bytes on
the events executor, in one thread that serves the answers between sends: what it measures
is the node and DDS, not its own Python. Also
reported: the node's own processing time (status ``latency_ms``, sampled at the node's
``status_rate``), the node process's CPU time per answered body-frame (user + system, all its
threads, from /proc; also on top of its idle CPU, measured for two seconds before the input
starts), the frames answered later than the next input frame, the output rate
per body and the load average. ``--burners N`` runs N busy processes alongside, to measure
under load. Before each run, the node's TF path without DDS (``read_tf`` and
``FingerSynthesizer.process`` on the same messages, in this process) is timed too: its CPU
per body-frame moves less with the machine's load than the node's. Prints a table and
writes JSON.

Usage::

    python -m finger_synth.tools.latency_bench --model model.npz --bodies 1 6 12 --seconds 15 \\
        --json out/latency.json
"""

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

from finger_synth.nodes.bench_messages import serialized_bench_messages, TF_LAYOUTS
from finger_synth.nodes.endpoint_matching import wait_matched
from finger_synth.nodes.latency_probe import Probe, probe_context, RATE
from finger_synth.nodes.local_discovery import keep_discovery_local
from finger_synth.nodes.parameters import resolve_package_uri
from finger_synth.nodes.tf_cdr import read_tf
from finger_synth.synthesis.parameters import SetupError
from finger_synth.tools.graph_runner import start_node_process, stop_node_process
import numpy as np

# The console script of setup.py (``ros2 run finger_synth finger_synth_latency_bench``).
PROG = 'finger_synth_latency_bench'
_BASE_NS = 1_700_000_000 * 10**9
# A busy loop: one burner keeps one core busy.
BURNER = 'while True:\n    pass\n'


def synthetic_model(path):
    """Write a model of synthetic HHMM chains (40 sub-models x 30 states) when none is given."""
    from finger_synth.evaluation.synthetic import make_synthetic_hhmm
    from finger_synth.learn.features import HandFeatureSpec
    from finger_synth.learn.model import FingerModel
    from finger_synth.learn.model_file import save_model
    from finger_synth.motion.finger_angles import joint_names
    spec = HandFeatureSpec()
    sides = ('left', 'right')
    model = FingerModel(hands={side: make_synthetic_hhmm(40, 30, n_hand=spec.n_features,
                                                         seed=k)
                               for k, side in enumerate(sides)},
                        feature_spec=spec.to_dict(),
                        joint_names={side: joint_names(side) for side in sides},
                        metadata={'note': 'synthetic chains, latency benchmark only'})
    save_model(model, path)
    return path


def start_burners(count: int) -> list:
    """Start ``count`` busy processes (the load of the ``--burners`` option)."""
    return [subprocess.Popen([sys.executable, '-c', BURNER]) for _ in range(count)]


def stop_burners(burners) -> None:
    """Stop the processes of :func:`start_burners`."""
    for burner in burners:
        burner.kill()
        burner.wait()


def node_synthesizer(model_path):
    """Return the FingerSynthesizer the node builds of ``model_path`` (SetupError: cannot)."""
    from finger_synth.synthesis.parameters import PARAMETERS, synthesizer_from_parameters
    values = {name: default for name, (default, _) in PARAMETERS.items()}
    values['model_path'] = str(model_path)
    synthesizer, _ = synthesizer_from_parameters(values,
                                                 resolve_package_uri(values['urdf_path']))
    return synthesizer


def in_process_cpu(model_path, n_bodies: int, n_frames: int, layout: str = 'frame',
                   paced: bool = False) -> float:
    """
    CPU ms per body-frame of the node's TF path without DDS, on the bench's own messages.

    ``read_tf`` and ``FingerSynthesizer.process`` (the node's parameter defaults) over
    ``n_frames`` frames of ``n_bodies`` bodies, serialised TFMessages in ``layout`` (see
    :func:`~finger_synth.nodes.bench_messages.bench_messages`); the first tenth warms up and
    is not counted. Back to back, or with ``paced`` one frame every 1 / RATE s, sleeping in
    between as the node does: the same work costs more CPU after an idle gap (caches evicted,
    a core clocked down), and the difference of the two is that cost, with no DDS in it.
    """
    synthesizer = node_synthesizer(model_path)
    period_ns = int(round(1e9 / RATE))
    data = serialized_bench_messages(n_bodies, n_frames, layout, _BASE_NS, period_ns)
    warm = n_frames // 10
    answered = 0
    paced_start = time.perf_counter()
    with np.errstate(all='ignore'):
        for i, messages in enumerate(data):
            if paced:
                time.sleep(max(paced_start + i / RATE - time.perf_counter(), 0.0))
            if i == warm:
                # This thread's CPU only: the bench's DDS threads would count in process_time.
                start = time.thread_time()
                answered = 0
            for raw in messages:
                answered += len(synthesizer.process(read_tf(raw),
                                                    _BASE_NS + i * period_ns).results)
    return (time.thread_time() - start) * 1e3 / max(answered, 1)


def start_node(model_path, log, max_bodies: int = 6):
    """Start finger_synth_node with the package defaults, this model and ``max_bodies``."""
    config = Path(__file__).resolve().parents[2] / 'config' / 'finger_synth.yaml'
    return start_node_process('finger_synth.nodes.finger_synth_node', log,
                              {'model_path': model_path, 'max_bodies': max(6, max_bodies)},
                              [config] if config.is_file() else [])


def format_table(results) -> str:
    """Return the results as a plain-text table."""
    lines = ['bodies  burners  input Hz  output Hz/body  answered  late  TF->JointState ms: '
             'median    p99    max  node ms: median    p99  CPU ms/body-frame: node  '
             'above idle  in-process  paced  load']
    for r in results:
        lat, proc = r['tf_to_joint_state'], r['node_processing']
        # None (JSON null): --paced-frames 0 did not run it.
        paced = r.get('in_process_paced_cpu_ms_per_body_frame')
        paced = '-' if paced is None else f'{paced:.2f}'
        lines.append(f"{r['bodies']:>6}  {r['burners']:>7}  {r['input_rate_hz']:>8.2f}  "
                     f"{r['output_rate_hz_per_body']:>14.2f}  {r['answered_fraction']:>8.1%}  "
                     f"{r['late_frames']:>4}  "
                     f"{lat['median_ms']:>25.2f} {lat['p99_ms']:>6.2f} {lat['max_ms']:>6.2f}  "
                     f"{proc['median_ms']:>15.2f} {proc['p99_ms']:>6.2f}  "
                     f"{r['node_cpu_ms_per_body_frame']:>23.2f}  "
                     f"{r['node_cpu_ms_per_body_frame_above_idle']:>10.2f}  "
                     f"{r['in_process_cpu_ms_per_body_frame']:>10.2f}  "
                     f'{paced:>5}  '
                     f"{r['load_average_1min'][0]:.1f}-{r['load_average_1min'][1]:.1f}")
    return '\n'.join(lines)


def run_one(context, model, n_bodies: int, n_burners: int, args, log_path: Path):
    """Start the node (and the burners), measure one run; its result, or None if no node."""
    burners = start_burners(n_burners)
    run = f"{n_bodies} bod{'y' if n_bodies == 1 else 'ies'}, {n_burners} burners"
    # The in-process timing takes seconds (15 for 6 bodies here) before the node starts.
    print(f'{PROG}: {run}: timing in process ({args.in_process_frames} frames'
          + (f', then {args.paced_frames} paced at {RATE:g} Hz' if args.paced_frames else '')
          + ') ...', file=sys.stderr, flush=True)
    in_process = in_process_cpu(model, n_bodies, args.in_process_frames, args.tf_layout)
    paced = (in_process_cpu(model, n_bodies, args.paced_frames, args.tf_layout, paced=True)
             if args.paced_frames else None)
    log = open(log_path, 'w')
    process = start_node(model, log, n_bodies)
    probe = None
    try:
        probe = Probe(context, n_bodies, args.seconds, args.tf_layout)
        if not wait_matched(probe):
            print(f'{PROG}: the node did not come up:\n' + log_path.read_text(),
                  file=sys.stderr)
            return None
        print(f'{PROG}: {run}: the node over DDS, {args.seconds:g} s ...', file=sys.stderr,
              flush=True)
        result = probe.run(process.pid, warmup=args.warmup)
        result['burners'] = n_burners
        result['in_process_cpu_ms_per_body_frame'] = in_process
        result['in_process_paced_cpu_ms_per_body_frame'] = paced
        return result
    finally:
        # The node and burners first: a probe that failed to start must not leave them running.
        stop_node_process(process)
        stop_burners(burners)
        if probe is not None:
            probe.close()
        log.close()


def main(argv=None) -> int:
    """Run the benchmark; return 0, 1 when the node does not come up, 2 on bad arguments."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split('\n\n')[0])
    parser.add_argument('--model', help='model file (default: a synthetic 2 x 1200-state one)')
    parser.add_argument('--bodies', type=int, nargs='+', default=[1, 6],
                        help='body counts to run, one node start each (default: 1 6)')
    parser.add_argument('--seconds', type=float, default=10.0,
                        help='measured seconds per run, > 0 (default: 10)')
    parser.add_argument('--warmup', type=float, default=2.0,
                        help='seconds published before measuring (discovery, first frames; '
                        'default: 2)')
    parser.add_argument('--burners', type=int, nargs='+', default=[0],
                        help='busy processes to run alongside, one run per value and body '
                        'count (default: 0)')
    parser.add_argument('--in-process-frames', type=int, default=300,
                        help='frames of the in-process timing before each run, >= 10 '
                        '(default: 300)')
    parser.add_argument('--paced-frames', type=int, default=150,
                        help='frames of the in-process timing paced at 30 Hz, idle in between '
                             'as the node is, 0 (not run) or >= 10 (default: 150, 5 s)')
    parser.add_argument('--tf-layout', choices=TF_LAYOUTS, default='frame',
                        help="'frame': one TFMessage per frame for all bodies (the bridge's); "
                        "'body': one per body and frame (default: frame)")
    parser.add_argument('--json', help='write the results to this file')
    args = parser.parse_args(argv)
    for option, bad, rule in (('--bodies', min(args.bodies) < 1, '>= 1'),
                              ('--burners', min(args.burners) < 0, '>= 0'),
                              ('--in-process-frames', args.in_process_frames < 10, '>= 10'),
                              ('--paced-frames', 0 < args.paced_frames < 10
                               or args.paced_frames < 0, '0 or >= 10')):
        if bad:
            value = getattr(args, option[2:].replace('-', '_'))
            shown = ' '.join(map(str, value)) if isinstance(value, list) else value
            parser.error(f'{option} must be {rule} (got {option} {shown})')
    if not (args.seconds > 0 and args.warmup >= 0):
        parser.error(f'--seconds must be > 0 and --warmup >= 0 (got --seconds {args.seconds:g} '
                     f'--warmup {args.warmup:g})')
    if args.json and Path(args.json).is_dir():
        # Before any run: a bad --json must not cost the whole benchmark.
        parser.error(f'--json {args.json}: is a folder, expected a file name')
    # Loopback only, and a domain of its own so that other graphs on the machine stay out.
    keep_discovery_local()
    os.environ.setdefault('ROS_DOMAIN_ID', str(51 + os.getpid() % 51))  # as the demo's
    os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
    with tempfile.TemporaryDirectory() as scratch:
        model = args.model or synthetic_model(Path(scratch) / 'synthetic.npz')
        results = []
        try:
            # Once before any run: an unreadable --model is one error line, and no run starts.
            node_synthesizer(model)
            with probe_context() as context:
                for n_burners in args.burners:
                    for n_bodies in args.bodies:
                        result = run_one(context, model, n_bodies, n_burners, args,
                                         Path(scratch) / f'node_{n_bodies}_{n_burners}.log')
                        if result is None:
                            return 1
                        results.append(result)
        except SetupError as error:  # an unreadable --model
            print(f'{PROG}: error: --model: {error}', file=sys.stderr)
            return 2
    report = {'model': str(args.model or 'synthetic'), 'rate_hz': RATE,
              'blas_threads': os.environ.get('OPENBLAS_NUM_THREADS', 'unset'),
              'tf_layout': args.tf_layout,
              'results': results}
    print(format_table(results))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(report, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
