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
The HHMM's finger read-out: the conditional finger means of eq. 6, offset_j + G_j h.

The gains are per state (``gain_type='state'``, shape (S, F, H)) or per sub-model
(``'submodel'``, (K, F, H)); either way a weighted sum over a run of states is one product
over contiguous arrays, with no per-state copy of the gains.
"""

from finger_synth.learn.gaussian import conditional_mean
import numpy as np


class FingerRegression:
    """
    Conditional finger means of S states.

    Parameters
    ----------
    gains
        (S, F, H) or (K, F, H) regression gains.
    offsets
        (S, F) regression offsets (radians).
    gain_type
        'state' or 'submodel': what the first axis of gains indexes.
    state_submodel
        (S,) int, each state's sub-model.
    submodel_start
        (K,) int, each sub-model's first state.

    """

    def __init__(self, gains, offsets, gain_type, state_submodel, submodel_start):
        """Keep the fitted arrays (no copies)."""
        self._gains = gains
        self._offsets = offsets
        self._per_submodel = gain_type == 'submodel'
        self._state_submodel = state_submodel
        self._submodel_start = submodel_start
        self._n_finger, self._n_hand = gains.shape[1:]

    def weighted_mean(self, h, weight, start=0):
        """
        Weighted sum of the conditional finger means of a contiguous run of states.

        Parameters
        ----------
        h
            (H,) hand features.
        weight
            (n,) weights of states ``start .. start + n - 1`` (zeros allowed).
        start
            first state of the run.

        Returns
        -------
        (F,) weighted finger mean (radians; not normalised by the weight sum).

        """
        stop = start + weight.shape[0]
        target = weight @ self._offsets[start:stop]
        if not self._per_submodel:
            gain = weight @ self._gains[start:stop].reshape(stop - start, -1)
        else:
            first = int(self._state_submodel[start])
            last = int(self._state_submodel[stop - 1]) + 1
            edges = np.maximum(self._submodel_start[first:last], start) - start
            per_submodel = np.add.reduceat(weight, edges)
            gain = per_submodel @ self._gains[first:last].reshape(last - first, -1)
        return target + gain.reshape(self._n_finger, self._n_hand) @ h

    def weighted_mean_rows(self, hand_frames, weights):
        """
        :meth:`weighted_mean` over all states for B frames at once.

        Parameters
        ----------
        hand_frames
            (B, H) hand features.
        weights
            (B, S) weights of every state (zeros allowed).

        Returns
        -------
        (B, F) weighted finger means (radians; not normalised by the weight sums).

        """
        target = weights @ self._offsets
        if self._per_submodel:
            weights = np.add.reduceat(weights, self._submodel_start, axis=1)
        gain = (weights @ self._gains.reshape(len(self._gains), -1)).reshape(
            -1, self._n_finger, self._n_hand)
        return target + np.einsum('bfh,bh->bf', gain, hand_frames)

    def means(self, h, states):
        """
        Conditional finger means of some states.

        Parameters
        ----------
        h
            (H,) hand features.
        states
            int array of n state indices.

        Returns
        -------
        (n, F) finger means (radians).

        """
        offsets = np.take(self._offsets, states, axis=0)
        if self._per_submodel:
            # One gain product per sub-model, not one gathered (F, H) copy per state.
            used, inverse = np.unique(np.take(self._state_submodel, states),
                                      return_inverse=True)
            return offsets + np.take(np.take(self._gains, used, axis=0) @ h, inverse, axis=0)
        return conditional_mean(np.take(self._gains, states, axis=0), offsets, h)
