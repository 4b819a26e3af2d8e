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
A SYNTHETIC labelled gesture corpus: BVH takes of body and fingers, plus ``labels.csv``.

Real body-plus-finger motion capture with repeated labelled gestures is not to be had here,
so this generator stands in for it (for the tests and the default demo). Nothing in it is
measured from people: the gesture shapes are hand-designed (:mod:`.gestures`), the arms are
solved by inverse kinematics and every move follows a minimum-jerk profile. It is meant to be
plausible and to have the structure the method needs, not to be realistic.

Default layout (``generate_corpus(out_dir, seed=0)``):

- ``rep01.bvh`` .. ``rep08.bvh``: the protocol of Joerg et al. 2012, each take holding the
  eight classes once, in a seeded shuffled order; each gesture is preparation, stroke, hold
  and retraction from and back to a rest pose, with short rests between. So leave-one-take-out
  gives eight folds with one repetition of every class each.
- ``free01.bvh``, ``free02.bvh``: freeform takes chaining gestures with transitions that go
  only part way back to rest, like conversation.
- Every take is a different performer (body proportions), tempo, amplitude and hold length.
- 120 fps, Vicon / MotionBuilder joint names, metres, Y up, facing +Z.
- ``labels.csv``: ``file,class,start_frame,end_frame`` rows covering each take end to end in
  order; frames are 0-based and both ends inclusive (the next row starts at ``end_frame + 1``);
  ``class`` is empty for rest and transition stretches. A gesture's row spans its preparation
  to the end of its retraction.
- ``corpus.json``: the seed, the generator version and each take's performer and style.

The ``solo`` style (``generate_corpus(out_dir, seed, style='solo')``) is a second design,
independent of the first, so that settings are not chosen on one corpus: the six
orientation-dominated classes of :mod:`.solo_gestures` (offer, calm, chop, thumbs down, stop,
beckon), whose wrist paths overlap and whose forearm roll and hand direction differ; one
gesture per take (``take01`` ..) with rest margins of 0.3 to 0.6 s; the right arm gestures
while the left one idles at rest with small drifts; three performers, each performing every
class in turn; 60 fps; Mixamo names (``mixamorig:``, fingertip joints ``...4``), centimetres,
XYZ channel order (:mod:`.rigs`). Labels and ``corpus.json`` as above; ``corpus.json`` also
names the style.
"""

import csv
import functools
import json
from pathlib import Path
import sys

from finger_synth.corpus.animate import animate
from finger_synth.corpus.choreography import (
    key_freeform, key_protocol, key_single, PerformerStyle, TakeKeys)
from finger_synth.corpus.gestures import GESTURE_CLASSES
from finger_synth.corpus.performer import performer_skeleton, Proportions
from finger_synth.corpus.rigs import to_mixamo
from finger_synth.corpus.solo_gestures import SOLO_CLASSES, SOLO_REST_FINGERS
from finger_synth.corpus.solo_gestures import SOLO_REST_POSE, SOLO_SHAPES
from finger_synth.motion.bvh import Motion
from finger_synth.motion.bvh_writer import write_bvh
from finger_synth.motion.mapping import MappingError, resolve_mapping
from finger_synth.motion.take import MocapTake, read_take
import numpy as np


__all__ = ['GESTURE_CLASSES', 'generate_corpus', 'generate_take', 'TakeSpec', 'default_takes',
           'corpus_take', 'take_provider', 'STYLES', 'style_takes']

GENERATOR_VERSION = 1
FPS = 120.0
LABELS_FILE = 'labels.csv'
CORPUS_PREFIX = 'corpus:'
DEFAULT_TAKE = CORPUS_PREFIX + 'rep01'
META_FILE = 'corpus.json'
DEFAULT_STYLE = 'joerg'
# Per style: frame rate, classes, the take kinds it is made of, and the rig it writes.
STYLES = {
    'joerg': {'fps': FPS, 'classes': GESTURE_CLASSES, 'kinds': ('protocol', 'freeform'),
              'rig': 'vicon, metres'},
    'solo': {'fps': 60.0, 'classes': SOLO_CLASSES, 'kinds': ('single',),
             'rig': 'mixamo, centimetres'},
}
SOLO_PERFORMERS = 3


class TakeSpec:
    """
    What one take holds.

    Parameters
    ----------
    name : str
        File stem ('rep01').
    kind : str
        'protocol' (every class once, full rests) or 'freeform' (chained gestures), the
        default style; 'single' (one gesture of ``gesture``), the solo style.
    index : int
        Position of the take in the corpus; with the corpus seed it seeds the take.
    n_gestures : int
        Freeform only: how many gestures to chain.
    gesture : str, optional
        Single only: the class, one of ``SOLO_CLASSES``.
    performer : int
        Single only: which of the corpus's performers (seeded bodies) plays the take.

    """

    def __init__(self, name, kind, index, n_gestures=12, gesture=None, performer=0):
        """Keep the fields; ValueError for an unknown kind or class."""
        if kind not in ('protocol', 'freeform', 'single'):
            raise ValueError(f"kind must be 'protocol', 'freeform' or 'single', got {kind!r}")
        if kind == 'single' and gesture not in SOLO_CLASSES:
            raise ValueError(f'a single take needs a gesture of {SOLO_CLASSES}, got {gesture!r}')
        self.name, self.kind, self.index, self.n_gestures = name, kind, int(index), n_gestures
        self.gesture, self.performer = gesture, int(performer)


def default_takes(n_protocol=8, n_freeform=2):
    """Return the TakeSpecs of the default layout: rep01..repNN then free01..freeMM."""
    if n_protocol < 0 or n_freeform < 0:
        raise ValueError('take counts must be >= 0')
    takes = [TakeSpec(f'rep{i + 1:02d}', 'protocol', i) for i in range(n_protocol)]
    takes += [TakeSpec(f'free{i + 1:02d}', 'freeform', 100 + i) for i in range(n_freeform)]
    return takes


def solo_takes(n_takes=30):
    """
    Return the TakeSpecs of the solo style: take01..takeNN, one gesture each.

    Take ``i`` (0-based) holds class ``SOLO_CLASSES[i % 6]`` played by performer
    ``(i // 6) % SOLO_PERFORMERS``, so every performer plays every class in turn.
    """
    if n_takes < 1:
        raise ValueError('the solo style needs at least 1 take')
    return [TakeSpec(f'take{i + 1:02d}', 'single', i, gesture=SOLO_CLASSES[i % len(SOLO_CLASSES)],
                     performer=(i // len(SOLO_CLASSES)) % SOLO_PERFORMERS)
            for i in range(n_takes)]


def style_takes(style=DEFAULT_STYLE, n_takes=None, n_freeform=None):
    """
    Return the default TakeSpecs of a corpus style.

    Parameters
    ----------
    style : str
        A key of ``STYLES``.
    n_takes : int, optional
        Protocol takes (default style, default 8) or one-gesture takes (solo, default 30).
    n_freeform : int, optional
        Freeform takes of the default style (default 2); the solo style has none.

    """
    _check_style(style)
    if style == 'solo':
        if n_freeform:
            raise ValueError('the solo style has no freeform takes')
        return solo_takes(30 if n_takes is None else n_takes)
    return default_takes(8 if n_takes is None else n_takes,
                         2 if n_freeform is None else n_freeform)


def _check_style(style):
    if style not in STYLES:
        raise ValueError(f'unknown corpus style {style!r} (styles: {", ".join(STYLES)})')


def generate_take(spec, seed=0, fps=FPS):
    """
    Synthesise one take.

    Parameters
    ----------
    spec : TakeSpec
        Which take.
    seed : int
        Corpus seed; with ``spec.index`` it seeds everything in the take.
    fps : float
        Frame rate of the result.

    Returns
    -------
    motion : finger_synth.motion.bvh.Motion
        The take (Vicon names, metres, channels Xposition Yposition Zposition on the root,
        then Zrotation Xrotation Yrotation on every joint; a 'single' take: Mixamo names,
        centimetres, Xrotation Yrotation Zrotation).
    labels : list of (str, int, int)
        ``(class or '', start_frame, end_frame)`` rows covering the take, ends inclusive.
    info : dict
        The performer's proportions and style (JSON-friendly).

    """
    rng = np.random.default_rng([int(seed), spec.index])
    if spec.kind == 'single':
        # The solo style's few performers: the body is seeded by the performer, not the take.
        proportions = Proportions.sample(np.random.default_rng([int(seed), spec.performer, 7]))
        style = PerformerStyle(rng, SOLO_REST_POSE, SOLO_REST_FINGERS)
        take = TakeKeys(rng, style, SOLO_SHAPES)
    else:
        proportions = Proportions.sample(rng)
        style = PerformerStyle(rng)
        take = TakeKeys(rng, style)
    skeleton = performer_skeleton(proportions)
    mapping = resolve_mapping('vicon', skeleton)
    if spec.kind == 'protocol':
        duration = key_protocol(take, rng)
    elif spec.kind == 'freeform':
        duration = key_freeform(take, rng, spec.n_gestures)
    else:
        duration = key_single(take, rng, spec.gesture)
    n_frames = int(np.ceil(duration * fps)) + 1
    times = np.arange(n_frames) / fps
    curves = {name: ch.evaluate(times) for name, ch in take.channels.items()}
    rotations, root = animate(skeleton, mapping, times, curves, rng)
    if spec.kind == 'single':
        motion = to_mixamo(skeleton, 1.0 / fps, rotations, root)
    else:
        motion = Motion.from_local(skeleton, 1.0 / fps, rotations, root, order='ZXY')
    labels = _label_rows(take.intervals, fps, n_frames)
    info = {'kind': spec.kind, 'proportions': vars(proportions), 'style': style.to_dict(),
            'frames': n_frames}
    if spec.kind == 'single':
        info.update(gesture=spec.gesture, performer=spec.performer)
    return motion, labels, info


def corpus_take(name='rep01'):
    """
    Return one take of the default corpus (seed 0, 120 fps), made in memory.

    Parameters
    ----------
    name : str
        ``rep01`` .. ``rep08``, ``free01``, ``free02``.

    Returns
    -------
    MocapTake
        Vicon naming, metres, no file.

    Raises
    ------
    ValueError
        ``name`` is not a take of the default corpus (the message lists them).

    """
    specs = {spec.name: spec for spec in default_takes()}
    if name not in specs:
        raise ValueError(f'{CORPUS_PREFIX}{name}: no such take in the default corpus '
                         f'({", ".join(specs)})')
    motion, _, _ = generate_take(specs[name], seed=0)
    return MocapTake(name, motion, resolve_mapping('vicon', motion.skeleton))


def _file_take(path, mapping, scale):
    try:
        return read_take(path, mapping, scale)
    except MappingError as error:
        raise MappingError(f'{path}: {error}') from None


def take_provider(source, mapping=None, scale=1.0):
    """
    Return the motion provider of a take named by a path or ``'corpus:<take>'``.

    Parameters
    ----------
    source : str, os.PathLike or None
        A BVH file, or ``'corpus:<take>'`` for a take of the default corpus made in memory
        (:func:`corpus_take`); None or '' means :data:`DEFAULT_TAKE`.
    mapping : None, str, dict or SkeletonMapping
        Joint mapping of a file (None: detect the preset).
    scale : float or None
        File units to metres (None: detect centimetre files).

    Returns
    -------
    callable
        Without arguments, loads and returns the MocapTake; ValueError (BVHError,
        MappingError) or OSError naming the take when it cannot, and ValueError for a
        ``mapping`` given with a corpus take.

    """
    source = str(source) if source else DEFAULT_TAKE
    if source.startswith(CORPUS_PREFIX):
        if mapping is not None:
            # A corpus take brings its own rig; a mapping given for it would go unused.
            return functools.partial(_refuse, f'{source}: a mapping ({mapping!r}) applies to a '
                                              'BVH file; a corpus take brings its own')
        return functools.partial(corpus_take, source[len(CORPUS_PREFIX):])
    return functools.partial(_file_take, source, mapping, scale)


def _refuse(message: str):
    raise ValueError(message)


def _label_rows(intervals, fps, n_frames):
    """Tile frames 0 .. n_frames - 1 with gesture rows and unlabelled gaps, ends inclusive."""
    rows, cursor = [], 0
    for cls, start, end in intervals:
        first = max(int(round(start * fps)), cursor)
        last = min(int(round(end * fps)), n_frames) - 1
        if first > cursor:
            rows.append(('', cursor, first - 1))
        rows.append((cls, first, last))
        cursor = last + 1
    if cursor < n_frames:
        rows.append(('', cursor, n_frames - 1))
    return rows


def generate_corpus(out_dir, seed=0, progress=True, takes=None, fps=None, style=DEFAULT_STYLE):
    """
    Write the synthetic corpus (BVH takes, ``labels.csv``, ``corpus.json``) to ``out_dir``.

    Parameters
    ----------
    out_dir : str or os.PathLike
        Destination folder (created; files of the same names are overwritten).
    seed : int
        The corpus seed: the same seed gives byte-identical files.
    progress : bool
        Report each take on stderr.
    takes : list of TakeSpec, optional
        Default: :func:`style_takes` of ``style`` (8 protocol and 2 freeform takes; solo: 30
        one-gesture takes). Their kinds must be the style's.
    fps : float, optional
        Frame rate of the takes (default the style's: 120, solo 60).
    style : str
        'joerg' (the default layout) or 'solo' (see the module docstring).

    Returns
    -------
    list of pathlib.Path
        The BVH files written, in take order.

    """
    _check_style(style)
    takes = style_takes(style) if takes is None else list(takes)
    fps = STYLES[style]['fps'] if fps is None else fps
    names = [t.name for t in takes]
    if len(set(names)) != len(names):
        raise ValueError(f'take names repeat: {names}')
    foreign = [t.name for t in takes if t.kind not in STYLES[style]['kinds']]
    if foreign:
        raise ValueError(f'takes {foreign} are not of the {style!r} style (its kinds: '
                         f'{", ".join(STYLES[style]["kinds"])})')
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths, meta, all_rows = [], {}, []
    for k, spec in enumerate(takes):
        motion, rows, info = generate_take(spec, seed, fps)
        path = out / f'{spec.name}.bvh'
        write_bvh(motion, path, precision=4)
        paths.append(path)
        meta[path.name] = info
        all_rows.extend((path.name,) + row for row in rows)
        if progress:
            n_gestures = sum(1 for r in rows if r[0])
            what = spec.gesture if spec.kind == 'single' else f'{n_gestures} gestures'
            print(f'corpus: [{k + 1}/{len(takes)}] {path.name}: {spec.kind}, {what}, '
                  f'{motion.n_frames} frames ({motion.duration:.1f} s)',
                  file=sys.stderr, flush=True)
    with open(out / LABELS_FILE, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream, lineterminator='\n')
        writer.writerow(['file', 'class', 'start_frame', 'end_frame'])
        writer.writerows(all_rows)
    document = {'generator': 'finger_synth.corpus (synthetic)', 'version': GENERATOR_VERSION,
                'seed': int(seed), 'fps': fps, 'classes': list(STYLES[style]['classes']),
                'takes': meta}
    if style != DEFAULT_STYLE:
        # The default corpus.json stays byte-identical to the one before styles existed.
        document.update(style=style, rig=STYLES[style]['rig'])
    with open(out / META_FILE, 'w', encoding='utf-8') as stream:
        json.dump(document, stream, indent=1, sort_keys=True)
        stream.write('\n')
    return paths
