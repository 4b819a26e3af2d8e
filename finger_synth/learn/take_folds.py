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
How takes are split into folds: leave one take out, k shuffled folds, consecutive blocks.

The evaluation's outer folds (:mod:`~finger_synth.evaluation.protocol`) and training's own
inner cross-validation (:mod:`~finger_synth.learn.readout_share`) cut takes the same way.
"""

import dataclasses

import numpy as np


def leave_one_out(n_takes):
    """Return LOO folds: a list of (train indices, held-out indices)."""
    return [([j for j in range(n_takes) if j != i], [i]) for i in range(n_takes)]


def k_folds(n_takes, k, seed=0):
    """Return k shuffled folds of takes (held-out sets disjoint, covering every take)."""
    order = np.random.default_rng(seed).permutation(n_takes)
    parts = np.array_split(order, min(k, n_takes))
    return [(sorted(set(range(n_takes)) - set(p.tolist())), sorted(p.tolist())) for p in parts]


GUARD_SECONDS = 1.0


def cut_take(take, start, end, name):
    """Return frames ``start:end`` of ``take`` as a take of its own named ``name``."""
    index = slice(start, end)
    return dataclasses.replace(
        take, name=name, skeleton=take.skeleton.subset(index),
        fingers={side: angles[index] for side, angles in take.fingers.items()},
        labels=list(take.labels[index]))


def take_blocks(takes, k, guard_seconds=GUARD_SECONDS):
    """
    Cut every take into ``k`` consecutive blocks for leave-one-block-out folds.

    Each fold holds out one block of one take and trains on the other blocks of the same take
    only, less ``guard_seconds`` on each side of the held-out block (the neighbouring block
    loses its frames within the guard of the held-out one), so no frame next to a test frame
    is trained on. Meant for unlabelled real takes, one long performance each: every take is
    its own performer and rig, whose finger angles may be offset by a constant from another
    rig's (BEAT2 stores its fingers without the SMPL-X mean hand), so training across takes
    would measure the offset between rigs rather than the method; the mean pose of the fold
    is then that performer's.

    Parameters
    ----------
    takes
        list of Take (from :func:`finger_synth.learn.training.load_takes`).
    k
        blocks per take, at least 2.
    guard_seconds
        gap between training and test frames, seconds.

    Returns
    -------
    (pieces, folds, sources): ``pieces`` the list of takes the folds index (blocks ``name@b/k``,
    guarded neighbours ``name@b/k-`` or ``name@b/k+``), ``folds`` a list of (train indices,
    [held-out block index]) in take then block order, ``sources`` a dict block name -> the take it
    was cut from.

    Raises
    ------
    ValueError
        for ``k < 2`` or a take whose blocks would not be longer than two guards (naming the take).

    """
    k = int(k)
    if k < 2:
        raise ValueError('blocks: need at least 2 blocks per take, got %d' % k)
    pieces, index, folds, sources = [], {}, [], {}

    def piece(take, start, end, name):
        if name not in index:
            index[name] = len(pieces)
            pieces.append(cut_take(take, start, end, name))
        return index[name]

    for take in takes:
        rate = float(take.skeleton.rate)
        guard = int(round(guard_seconds * rate)) if np.isfinite(rate) else 0
        edges = np.linspace(0, len(take), k + 1).round().astype(int)
        if np.min(np.diff(edges)) <= 2 * guard:
            raise ValueError('blocks:%d: take %s has %d frames, too few for %d blocks longer '
                             'than two %.1f s guards' % (k, take.name, len(take), k,
                                                         guard_seconds))
        for b in range(k):
            name = '%s@%d/%d' % (take.name, b + 1, k)
            held = piece(take, edges[b], edges[b + 1], name)
            sources[name] = take.name
            train = []
            for c in range(k):
                if c == b - 1:
                    train.append(piece(take, edges[c], edges[c + 1] - guard,
                                       '%s@%d/%d-' % (take.name, c + 1, k)))
                elif c == b + 1:
                    train.append(piece(take, edges[c] + guard, edges[c + 1],
                                       '%s@%d/%d+' % (take.name, c + 1, k)))
                elif c != b:
                    train.append(piece(take, edges[c], edges[c + 1],
                                       '%s@%d/%d' % (take.name, c + 1, k)))
            folds.append((train, [held]))
    return pieces, folds, sources
