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
The whole demo in one call: corpus, model, the held-out take through the ROS graph, figures.

Stages (each announced on stderr, each failure reported as one line naming the stage):

1. ``corpus``: the synthetic labelled gesture corpus (seeded) into ``OUT/corpus``;
2. ``train``: load every take, hold one out, train the model on the others
   (``OUT/model.npz``);
3. ``input``: the held-out take through the simulated sensor, as a skeleton stream file for
   the bridge (``OUT/held_out_stream.jsonl``);
4. ``graph``: bridge, synthesis node and recorder as separate processes over DDS
   (``OUT/joint_states.jsonl``, and the node's own recording ``OUT/synthesis_bag``);
5. ``analyse``: outputs put back on the take's frames, scored; the same frames through the
   synthesis core for phase, gesture and a determinism check;
6. ``bag``: ``OUT/demo_bag``, a rosbag2 to play in RViz: the input (TF, markers, tracking),
   the ground truth and the synthesized JointState on the take's own time base;
7. ``figures``: ``OUT/animation.gif``, ``OUT/demo_frame.png``, ``OUT/finger_angles.png``,
   ``OUT/latency.png``; then ``OUT/summary.txt`` and ``OUT/summary.json``.
"""

import dataclasses
import json
import math
from pathlib import Path
import shutil

from finger_synth.bags.take import write_take_bag
from finger_synth.corpus.generator import default_takes, generate_corpus, style_takes
from finger_synth.demo.animation import AnimationData, render_animation
from finger_synth.demo.graph import run_graph
from finger_synth.demo.held_out import build_input, crop_take, offline_synthesis, RATE
from finger_synth.demo.plots import plot_angles, plot_latency
from finger_synth.demo.poses import PoseBuilder
from finger_synth.demo.results import evaluate, summary_dict, summary_text
from finger_synth.demo.stages import StageError, StageRunner
from finger_synth.learn.model_file import load_model, save_model
from finger_synth.learn.takes import load_takes
from finger_synth.learn.training import train_takes
from finger_synth.motion.finger_angles import joint_names
from finger_synth.sensor.kinect import SensorSkeleton
import numpy as np
from PIL import Image

STAGES = ('corpus', 'train', 'input', 'graph', 'analyse', 'bag', 'figures')
OUTPUTS = ('corpus', 'model.npz', 'held_out_stream.jsonl', 'joint_states.jsonl',
           'synthesis_bag', 'demo_bag', 'animation.gif', 'demo_frame.png',
           'finger_angles.png', 'latency.png', 'summary.txt', 'summary.json')
SYNTH_TOPIC = '/finger_joint_states'


@dataclasses.dataclass
class DemoOptions:
    """
    Settings of one demo run.

    ``quick`` runs the reduced demo (3 corpus takes, 12 s of the held-out take, a short
    animation) for tests; ``readme_frame`` also writes a small copy of the animation frame
    there (the README picture).
    """

    out: Path = Path('out/demo')
    hold_out: str = 'rep01'
    seed: int = 0
    quick: bool = False
    storage: str = 'mcap'
    readme_frame: Path = None
    verbose: bool = False


def _clean(out):
    # Only what an earlier run wrote: bags refuse to overwrite, and stale files would mislead.
    for name in OUTPUTS:
        path = out / name
        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists():
            path.unlink()


def _fill_forward(angles):
    filled = np.array(angles, dtype=float)
    for k in range(1, len(filled)):
        if not np.isfinite(filled[k]).all():
            filled[k] = filled[k - 1]
    return filled


def _animation_data(take, result):
    # The motion training loaded (at the sensor rate, in metres): no second read of the file.
    motion = take.motion
    mapping = take.mapping
    builder = PoseBuilder(motion, mapping)
    n = result.n_frames
    total = motion.n_frames

    def hand(side, angles):
        # The pose builder runs on the whole take; the played part is its first n frames.
        padded = np.zeros((total, 20))
        padded[:n] = angles[:n]
        pose = builder.hand(side, padded)
        return dataclasses.replace(pose, chains=pose.chains[:n], palm=pose.palm[:n])

    body = {name: line[:n] for name, line in builder.body().items()}
    up, forward = mapping.up_vector(), mapping.forward_vector()
    # Seen from the sensor in front of the performer: the performer's left on screen right.
    screen = np.stack([np.cross(up, forward), up])
    truth = {s: hand(s, result.truth[s]) for s in ('left', 'right')}
    synthesized = {s: hand(s, _fill_forward(result.synthesized[s])) for s in ('left', 'right')}
    return AnimationData(take.name, np.arange(n) / RATE, body, screen, truth, synthesized,
                         list(take.labels[:n]), result.phase, result.label)


def _json_safe(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


def corpus_takes(quick):
    """Return the TakeSpecs of the corpus the demo generates (``quick``: rep01..rep03)."""
    return default_takes(n_protocol=3, n_freeform=0) if quick else style_takes()


def check_hold_out(hold_out, quick):
    """
    Raise ValueError unless ``hold_out`` names a take of the demo's corpus.

    The names come from the generator's layout (:func:`corpus_takes`), so a wrong name costs
    nothing: no corpus is generated and no take loaded.
    """
    names = [spec.name for spec in corpus_takes(quick)]
    if hold_out not in names:
        raise ValueError(f'no take {hold_out!r} (takes: {", ".join(names)})')


def run_demo(options, runner=None):
    """
    Run every stage; return (summary text, summary dict).

    Raises
    ------
    ValueError
        ``options.hold_out`` names no take of the corpus (:func:`check_hold_out`), before
        any stage.
    StageError
        naming the stage that failed and why.

    """
    check_hold_out(options.hold_out, options.quick)
    out = Path(options.out)
    runner = runner or StageRunner(STAGES)
    quick = options.quick
    with runner.stage('corpus', f'generating the synthetic corpus into {out / "corpus"}'):
        out.mkdir(parents=True, exist_ok=True)
        _clean(out)
        generate_corpus(out / 'corpus', seed=options.seed, takes=corpus_takes(quick))
    with runner.stage('train', f'training a model, holding out {options.hold_out}'):
        all_takes = load_takes([out / 'corpus'], progress=True)
        held = next(t for t in all_takes if t.name == options.hold_out)
        training = [t for t in all_takes if t.name != options.hold_out]
        model = train_takes(training, progress=True)
        save_model(model, out / 'model.npz')
        model = load_model(out / 'model.npz')
    with runner.stage('input', 'playing the held-out take through the simulated sensor'):
        take = crop_take(held, 12.0 if quick else None)
        held_out = build_input(take, out / 'held_out_stream.jsonl', seed=options.seed)
        kept = sum(1 for f, k in zip(held_out.frames, held_out.frame_index)
                   if k >= 0 and f is not None)
        runner.say(f'{take.name}: {held_out.n_frames} frames ({held_out.n_frames / RATE:.1f} s)'
                   f', {kept} after sensor drops, {held_out.lead_in / RATE:.1f} s lead-in')
    with runner.stage('graph', 'running bridge -> finger_synth_node -> recorder over DDS'):
        records, _ = run_graph(out / 'model.npz', held_out.path, held_out.duration_s, out,
                               verbose=options.verbose)
    with runner.stage('analyse', 'aligning the output with the take and scoring it'):
        offline = offline_synthesis(model, held_out)
        result = evaluate(take, held_out, records, offline, model, training)
        if result.n_outputs == 0:
            raise ValueError('no recorded JointState matches a frame of the take')
    with runner.stage('bag', f'writing {out / "demo_bag"} (input, truth, synthesized)'):
        frames = [dataclasses.replace(f, time=k / RATE) for f, k in
                  zip(held_out.frames, held_out.frame_index) if k >= 0 and f is not None]
        sensor = SensorSkeleton.from_frames(frames)
        times = np.arange(result.n_frames) / RATE
        synth = np.hstack([result.synthesized['left'], result.synthesized['right']])
        write_take_bag(out / 'demo_bag', sensor, times, result.truth, storage=options.storage,
                       extra_joint_states={SYNTH_TOPIC: (
                           times, joint_names('left') + joint_names('right'), synth)})
    with runner.stage('figures', 'drawing the plots and the animation'):
        plot_angles(result, out / 'finger_angles.png')
        plot_latency(result, out / 'latency.png')
        data = _animation_data(take, result)
        # The README picture: the middle of the second gesture (its stroke or hold).
        gestures = result.gestures
        picture = None
        if gestures:
            _, _, start, end = gestures[min(1, len(gestures) - 1)]
            picture = (start + end) // 2
        render_animation(data, out / 'animation.gif', fps=5.0 if quick else 10.0,
                         step=6 if quick else 3, png_path=out / 'demo_frame.png',
                         png_frame=picture)
        if options.readme_frame is not None:
            image = Image.open(out / 'demo_frame.png')
            image = image.resize((image.width * 3 // 4, image.height * 3 // 4), Image.LANCZOS)
            Path(options.readme_frame).parent.mkdir(parents=True, exist_ok=True)
            image.quantize(64).save(options.readme_frame, optimize=True)
    text = summary_text(result, runner.timings, runner.total_s, out, OUTPUTS)
    numbers = _json_safe(summary_dict(result, runner.timings, runner.total_s))
    (out / 'summary.txt').write_text(text + '\n')
    (out / 'summary.json').write_text(json.dumps(numbers, indent=2) + '\n')
    return text, numbers


__all__ = ['DemoOptions', 'run_demo', 'StageError', 'STAGES']
