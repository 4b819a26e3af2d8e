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
The HHMM's transitions: the paper's phase priors and the banded frame-state chain.

Every state stays with ``a`` and advances with ``1 - a``; a sub-model's last state stays with
``1 - exit_probability`` and exits into the first states of the successor phases'
sub-models (spread by the phase transition, divided equally within a phase). Transitions into
phases that have no sub-model are dropped and the row renormalised; a phase none of whose
successors has a sub-model exits into the initial distribution. Stored as
vectors so one prediction step is O(S) plus an O(5 K) exit aggregation, never a dense S x S
matrix (:meth:`BandedTransitions.dense` builds it for references only).
"""

from finger_synth.learn.model_schema import N_PHASES, STOCHASTIC_TOLERANCE
import numpy as np

PAPER_PHASE_TRANSITIONS = np.array([
    [0.0, 1 / 3, 1 / 3, 0.0, 1 / 3],
    [0.0, 0.0, 0.5, 0.5, 0.0],
    [0.5, 0.0, 0.0, 0.5, 0.0],
    [0.0, 0.5, 0.0, 0.0, 0.5],
    [0.5, 0.0, 0.5, 0.0, 0.0],
])
PAPER_PHASE_TRANSITIONS.setflags(write=False)


def check_phase_transitions(matrix):
    """
    Validate a top-level transition matrix.

    Parameters
    ----------
    matrix
        (5, 5) non-negative, rows summing to 1.

    Returns
    -------
    (5, 5) float64 copy.

    Raises
    ------
    ValueError: wrong shape, negative or non-finite entries, or a row that does not sum to 1.

    """
    matrix = np.array(matrix, dtype=np.float64)
    if matrix.shape != (N_PHASES, N_PHASES):
        raise ValueError(f'phase_transitions: expected shape (5, 5), got {matrix.shape}')
    if not np.all(np.isfinite(matrix)) or np.any(matrix < 0):
        raise ValueError('phase_transitions: entries must be finite and >= 0')
    sums = matrix.sum(axis=1)
    bad = np.flatnonzero(np.abs(sums - 1.0) > STOCHASTIC_TOLERANCE)
    if bad.size:
        raise ValueError(f'phase_transitions: row {int(bad[0])} sums to {sums[bad[0]]:.6g}, '
                         'rows must be stochastic (sum to 1)')
    return matrix


class BandedTransitions:
    """
    The transitions of S frame-states in K left-to-right sub-models, as banded vectors.

    Parameters
    ----------
    transmat
        (5, 5) validated phase transitions.
    submodel_phase, submodel_start, submodel_length
        (K,) int: each sub-model's phase and its state range.
    startprob
        (K,) initial probability of each sub-model's first state.
    self_transition
        a, the stay probability of every state but the last of a sub-model.
    exit_probability
        leave probability of a sub-model's last state; None for ``1 - a``.

    """

    def __init__(self, transmat, submodel_phase, submodel_start, submodel_length, startprob,
                 self_transition, exit_probability):
        """Precompute the stay, advance, exit and entry vectors."""
        a_self = float(self_transition)
        exit_p = 1.0 - a_self if exit_probability is None else float(exit_probability)
        n_states = int(submodel_length.sum())
        self._submodel_phase = submodel_phase
        self._submodel_start = submodel_start
        last = submodel_start + submodel_length - 1
        self._last_state = last
        self._stay = np.full(n_states, a_self)
        self._stay[last] = 1.0 - exit_p
        self._advance = np.full(n_states, 1.0 - a_self)
        self._advance[last] = 0.0
        self._advance_head = np.ascontiguousarray(self._advance[:-1])
        self._exit = np.full(submodel_length.size, exit_p)
        # (K, 5) one-hot of each sub-model's phase: the exit aggregation of many rows at once.
        self._phase_of_submodel = np.eye(N_PHASES)[submodel_phase]
        self._entry = _entry_matrix(transmat, submodel_phase, startprob)
        start = np.zeros(n_states)
        start[submodel_start] = startprob
        start.setflags(write=False)
        self.state_startprob = start

    def predict(self, alpha):
        """
        One transition of the banded chain: ``alpha @ A`` without forming A.

        Parameters
        ----------
        alpha
            (S,) state probabilities (need not be normalised).

        Returns
        -------
        (S,) predicted probabilities (same total mass as ``alpha``).

        """
        predicted = alpha * self._stay
        predicted[1:] += alpha[:-1] * self._advance_head
        exit_mass = alpha[self._last_state] * self._exit
        phase_exit = np.bincount(self._submodel_phase, exit_mass, minlength=N_PHASES)
        predicted[self._submodel_start] += phase_exit @ self._entry
        return predicted

    def predict_rows(self, alphas):
        """
        :meth:`predict` of B rows at once.

        Parameters
        ----------
        alphas
            (B, S) state probabilities, one row per recursion.

        Returns
        -------
        (B, S) predicted probabilities; each row equals :meth:`predict` of it up to rounding
        (the exit mass is summed per phase by a product, not by ``bincount``).

        """
        predicted = alphas * self._stay
        predicted[:, 1:] += alphas[:, :-1] * self._advance_head
        phase_exit = (alphas[:, self._last_state] * self._exit) @ self._phase_of_submodel
        predicted[:, self._submodel_start] += phase_exit @ self._entry
        return predicted

    def dense(self):
        """Return the full (S, S) transition matrix (for tests and reference code only)."""
        n_states = self._stay.size
        matrix = np.zeros((n_states, n_states))
        index = np.arange(n_states)
        matrix[index, index] = self._stay
        matrix[index[:-1], index[1:]] += self._advance_head
        n_submodels = self._exit.size
        exits = np.outer(self._exit, np.ones(n_submodels)) * self._entry[self._submodel_phase]
        matrix[np.ix_(self._last_state, self._submodel_start)] += exits
        return matrix


def _entry_matrix(transmat, submodel_phase, startprob):
    """(5, K): entry mass into each sub-model's first state per unit of phase exit mass."""
    present = np.bincount(submodel_phase, minlength=N_PHASES)
    allowed = transmat * (present > 0)[None, :]
    sums = allowed.sum(axis=1, keepdims=True)
    share = np.divide(allowed, sums, out=np.zeros_like(allowed), where=sums > 0)
    per_sub = np.divide(1.0, present, out=np.zeros(N_PHASES), where=present > 0)
    entry = share[:, submodel_phase] * per_sub[submodel_phase][None, :]
    dead_end = sums[:, 0] <= 0
    entry[dead_end] = startprob[None, :]
    return np.ascontiguousarray(entry)
