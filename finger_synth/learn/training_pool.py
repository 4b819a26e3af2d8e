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
Training's work in a process pool: the workers to use, and the tasks they run.

:func:`~finger_synth.learn.training.train_takes` hands each take's hand features and each
phase's clustering (:func:`phase_chains`) to the pool; the model is the same for any number
of workers, since every task is a pure function of its inputs and the seed.
"""

import concurrent.futures
import os

from finger_synth.learn import clustering
from finger_synth.learn.hhmm import StateChain
import numpy as np

# Frames from which train_takes clusters in a process pool by default.
PARALLEL_MIN_FRAMES = 30000


def phase_chains(phase, wrists, fingers, hands, labels, params):
    """
    Cluster one phase's segments; one StateChain per cluster (a process-pool task).

    With ``params.split_labels`` each cluster is first split into its members of one class
    label each (:func:`label_groups`), so no sub-model mixes classes.
    """
    k_max = min(params.max_clusters, max(4, int(np.ceil(params.max_cluster_share * len(wrists)))))
    result = clustering.cluster_phase(wrists, fingers, max_clusters=k_max,
                                      length=params.cluster_length, seed=params.seed,
                                      fallback_variance=params.fallback_variance,
                                      wrist_weight=params.cluster_wrist_weight,
                                      min_variance=params.min_variance)
    chains = []
    for c, representative in enumerate(result.representatives):
        members = np.flatnonzero(result.labels == c)
        groups = (label_groups(members, labels, int(representative), wrists)
                  if params.split_labels else [(int(representative), members)])
        for group_representative, group in groups:
            samples = clustering.chain_samples(group_representative, group, hands, fingers,
                                               wrists, params.member_fingers)
            label = clustering.majority_label([labels[m] for m in group], include_empty=True)
            chains.append(StateChain(phase=phase, cluster=len(chains), label=label,
                                     samples=samples))
    return chains


def label_groups(members, labels, representative, wrists):
    """
    Split one cluster into its members of each class label, each with a representative.

    Orientation-dominated classes (the ``solo`` corpus style) share wrist paths and hand
    shapes, so k-means on wrist and fingers puts them into one cluster whose sub-model then
    votes for the majority class only; split, each class keeps a sub-model of its own, whose
    hand emissions the recursion can tell apart. Unlabelled members (``''``) form a group too.

    Parameters
    ----------
    members : np.ndarray, shape (M,) int
        Segment indices of the cluster.
    labels : sequence of str
        Class label per segment of the phase (``''``: unlabelled).
    representative : int
        The cluster's representative segment index (one of ``members``).
    wrists : list of np.ndarray, each (N_i, 3)
        Wrist trajectories per segment, arm lengths (to pick a group's medoid).

    Returns
    -------
    list of (int, np.ndarray)
        Per label in sorted order: the group's representative (the cluster's when it is a
        member, else the group's wrist DTW medoid) and its member indices (M_g,).

    """
    members = np.asarray(members, dtype=int)
    member_labels = np.array([str(labels[m]) for m in members], dtype=object)
    groups = []
    for label in sorted(set(member_labels)):
        group = members[member_labels == label]
        if representative in group:
            chosen = representative
        else:
            chosen = int(group[clustering.wrist_medoid([wrists[m] for m in group])])
        groups.append((chosen, group))
    return groups


def submit(executor, function, *args):
    """``executor.submit``, or a call in this thread when there is no executor."""
    if executor is not None:
        return executor.submit(function, *args)
    done = concurrent.futures.Future()
    done.set_result(function(*args))
    return done


def train_workers(workers, n_frames):
    """
    Return the processes to train with: ``workers``, or for None a choice by corpus size.

    None gives 2 (at most the CPUs) from ``PARALLEL_MIN_FRAMES`` frames, else 1: below that
    a process pool costs more (starting it imports the package in each worker) than it saves.

    Parameters
    ----------
    workers : int or None
        Asked for.
    n_frames : int
        Frames of the training takes.

    Returns
    -------
    int

    """
    if workers is None:
        workers = min(2, os.cpu_count() or 1) if n_frames >= PARALLEL_MIN_FRAMES else 1
    if int(workers) != workers or workers < 1:
        raise ValueError(f'workers must be a positive integer, got {workers!r}')
    return int(workers)
