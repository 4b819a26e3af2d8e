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
Two-level hierarchical HMM of the paper (section 4), flattened into banded arrays.

Top level: five segment states S1..S5 (phases P1..P5, 0-based ints 0..4) with a 5x5
transition matrix (the paper's priors by default). Second level: one left-to-right sub-model
per cluster, one state per frame of the cluster representative; their banded transitions are
:mod:`~finger_synth.learn.hhmm_transitions`. The initial distribution puts equal mass on the
first state of every sub-model (a stream may start in any phase).

All S frame-states of all sub-models are stored back to back (sub-model k occupies
``submodel_start_[k] : submodel_start_[k] + submodel_length_[k]``).

Hand emissions (recognition uses the hand marginal only) follow hmmlearn's
``covariance_type``: ``'full'`` (per-state hand block of the joint covariance),
``'diag'`` (its diagonal), ``'tied'`` (one pooled within-state hand covariance per sub-model)
or ``'tied_phase'`` (one per phase). On five held-out takes of the default corpus the mean
finger error of ``'tied_phase'`` (5.7 degrees) equalled ``'full'`` and ``'tied'`` (5.6), where
``'diag'`` lost 2 degrees. Their cost per frame: :mod:`~finger_synth.learn.hhmm_emissions`.
Fitting (:mod:`~finger_synth.learn.hhmm_statistics`) runs the statistics of
:mod:`~finger_synth.learn.gaussian`; the file layout is :mod:`~finger_synth.learn.model_schema`.
The finger regression (gain G and offset c of eq. 6, read out by
:mod:`~finger_synth.learn.hhmm_regression`) uses the per-state full joint covariance
(``gain_type='state'``) or a pooled within-state joint covariance per sub-model
(``gain_type='submodel'``, for very large models). The hyperparameters and their checks are
:mod:`~finger_synth.learn.hhmm_params`.
"""

from dataclasses import dataclass, field

from finger_synth.learn.gaussian import pooled_variance, regularisation_floor
from finger_synth.learn.hhmm_emissions import HandEmissions
from finger_synth.learn.hhmm_params import HHMMHyperparameters
from finger_synth.learn.hhmm_regression import FingerRegression
from finger_synth.learn.hhmm_statistics import (
    accumulate_sufficient_statistics, chain_blocks, check_chains, do_mstep,
    finite_chain_frames, initialize_sufficient_statistics)
from finger_synth.learn.hhmm_transitions import BandedTransitions
from finger_synth.learn.model_schema import (
    FITTED_ARRAYS, HYPERPARAMETER_ARRAYS, N_PHASES, read_arrays)
import numpy as np


@dataclass
class StateChain:
    """
    One cluster's training material: the representative's frames and the aligned members.

    Attributes
    ----------
    phase
        segment phase 0..4 (P1..P5).
    cluster
        cluster index within the phase.
    label
        gesture class label, '' when unlabelled.
    samples
        one array per frame-state, each (n_j, n_hand + n_finger): the representative's
        own frame plus the DTW-aligned frames of the other members ([h, f] concatenated).

    """

    phase: int
    cluster: int
    label: str = ''
    samples: list = field(default_factory=list)


class HierarchicalHMM(HHMMHyperparameters):
    """
    Hierarchical HMM over phases and per-cluster left-to-right sub-models.

    Hyperparameters (``__init__``) follow hmmlearn/scikit-learn habits; ``fit`` builds the
    fitted attributes (ending in ``_``):

    * ``n_states_`` S, ``n_submodels_`` K, ``n_features_`` D = H + F, ``n_finger_features_`` F
    * ``transmat_ (5, 5)`` the validated phase transitions, ``startprob_ (K,)``
    * ``submodel_phase_ (K,)``, ``submodel_cluster_ (K,)``, ``submodel_label_ (K,)`` str,
      ``submodel_start_ (K,)``, ``submodel_length_ (K,)``
    * ``state_submodel_ (S,)``, ``state_phase_ (S,)``
    * ``means_ (S, D)``; ``covariances_ (S, D, D)`` regularised joint covariances (None when
      ``store_covariances`` is False or the model was built without them)
    * ``hand_covariances_``: (S, H, H) full, (S, H) diag, (K, H, H) tied, (5, H, H) tied_phase
    * ``gains_ (S, F, H)`` (state) or ``(K, F, H)`` (submodel), ``offsets_ (S, F)``: the
      conditional finger mean of state j is ``offsets_[j] + gains_[g] @ h``.
    """

    def __init__(self, n_hand_features, phase_transitions=None, self_transition=0.5,
                 exit_probability=None, reg_abs=1e-4, reg_rel=0.02,
                 covariance_type='tied_phase',
                 gain_type='state', store_covariances=True):
        """
        Set hyperparameters.

        Parameters
        ----------
        n_hand_features
            H, the leading columns of each sample that are hand features.
        phase_transitions
            (5, 5) stochastic matrix, default PAPER_PHASE_TRANSITIONS.
        self_transition
            a_jj of every state, in (0, 1); next transition is 1 - a_jj.
        exit_probability
            probability of leaving a sub-model's last state, in (0, 1];
            default ``1 - self_transition``.
        reg_abs
            absolute variance floor added to covariance diagonals.
        reg_rel
            variance floor relative to the pooled variance of each dimension.
        covariance_type
            hand emission covariance, one of ``hhmm_params.COVARIANCE_TYPES``.
        gain_type
            finger regression gain per 'state' or per 'submodel'.
        store_covariances
            keep ``covariances_ (S, D, D)`` after fitting.

        """
        self.n_hand_features = n_hand_features
        self.phase_transitions = phase_transitions
        self.self_transition = self_transition
        self.exit_probability = exit_probability
        self.reg_abs = reg_abs
        self.reg_rel = reg_rel
        self.covariance_type = covariance_type
        self.gain_type = gain_type
        self.store_covariances = store_covariances

    # ------------------------------------------------------------------ fitting
    def fit(self, chains):
        """
        Fit per-state joint Gaussians and build the two-level structure.

        The steps follow hmmlearn's ``_BaseHMM.fit``: check, initialise the sufficient
        statistics, accumulate them block by block (bounded scratch memory), then the
        maximisation step turns them into parameters (pooled covariances, gains).

        Parameters
        ----------
        chains
            list of StateChain, one per cluster (sub-model), any phase order.

        Returns
        -------
        self.

        Raises
        ------
        ValueError: bad hyperparameters, non-stochastic phase transitions, or chains of
            the wrong shape or with non-finite samples (naming the chain and state).

        """
        transmat = self._check_hyperparameters()
        width = check_chains(chains, int(self.n_hand_features))
        variance = pooled_variance(finite_chain_frames(chains))
        floor = regularisation_floor(variance, self.reg_abs, self.reg_rel)
        params = self.get_params()
        stats = initialize_sufficient_statistics(params, chains, width)
        for first, stop in chain_blocks(stats.lengths):
            accumulate_sufficient_statistics(params, stats, chains, first, stop, floor)
        do_mstep(params, stats, floor)
        self._set_fitted(
            transmat=transmat, submodel_phase=stats.phases,
            submodel_cluster=np.array([int(c.cluster) for c in chains], dtype=np.int64),
            submodel_label=[str(c.label) for c in chains], submodel_length=stats.lengths,
            startprob=np.full(len(chains), 1.0 / len(chains)), means=stats.means,
            covariances=stats.covariances, hand_covariances=stats.hand_covariances,
            gains=stats.gains, offsets=stats.offsets)
        return self

    # ------------------------------------------------------------------ structure
    def _set_fitted(self, transmat, submodel_phase, submodel_cluster, submodel_label,
                    submodel_length, startprob, means, covariances, hand_covariances, gains,
                    offsets, readout_gain=None, readout_offset=None, readout_share=None):
        n_hand = int(self.n_hand_features)
        self.transmat_ = transmat
        self.submodel_phase_ = np.ascontiguousarray(submodel_phase, dtype=np.int64)
        self.submodel_cluster_ = np.ascontiguousarray(submodel_cluster, dtype=np.int64)
        self.submodel_label_ = np.array(list(submodel_label), dtype=np.str_)
        if self.submodel_label_.size == 0 or self.submodel_label_.dtype.itemsize == 0:
            self.submodel_label_ = self.submodel_label_.astype('<U1')
        self.submodel_length_ = np.ascontiguousarray(submodel_length, dtype=np.int64)
        self.startprob_ = np.ascontiguousarray(startprob, dtype=np.float64)
        self.n_submodels_ = int(self.submodel_length_.size)
        self.n_states_ = int(self.submodel_length_.sum())
        self.submodel_start_ = np.concatenate(
            [[0], np.cumsum(self.submodel_length_)[:-1]]).astype(np.int64)
        self.state_submodel_ = np.repeat(np.arange(self.n_submodels_), self.submodel_length_)
        self.state_phase_ = self.submodel_phase_[self.state_submodel_]
        self.means_ = np.ascontiguousarray(means, dtype=np.float64)
        self.covariances_ = covariances
        self.hand_covariances_ = np.ascontiguousarray(hand_covariances, dtype=np.float64)
        self.gains_ = np.ascontiguousarray(gains, dtype=np.float64)
        self.offsets_ = np.ascontiguousarray(offsets, dtype=np.float64)
        self.n_features_ = int(self.means_.shape[1])
        self.n_finger_features_ = self.n_features_ - n_hand
        self.readout_gain_ = None
        self.readout_offset_ = None
        self.readout_share_ = None
        if readout_gain is not None:
            self.set_readout(readout_gain, readout_offset, readout_share)
        self._compile()

    def set_readout(self, gain, offset, share=None):
        """
        Attach a ridge read-out of the fingers on h (:mod:`~finger_synth.learn.ridge_readout`).

        Parameters
        ----------
        gain
            (F, H) radians per feature unit.
        offset
            (F,) radians; the read-out of a frame is ``offset + gain @ h``.
        share
            its share of the output learned in training, in [0, 1]
            (:mod:`~finger_synth.learn.readout_share`), or None.

        Raises
        ------
        ValueError: shapes that do not match the model, or non-finite values.

        """
        gain = np.ascontiguousarray(gain, dtype=np.float64)
        offset = np.ascontiguousarray(offset, dtype=np.float64)
        shape = (self.n_finger_features_, int(self.n_hand_features))
        if gain.shape != shape or offset.shape != shape[:1]:
            raise ValueError(f'readout: expected gain {shape} and offset {shape[:1]}, got '
                             f'{gain.shape} and {offset.shape}')
        if not (np.all(np.isfinite(gain)) and np.all(np.isfinite(offset))):
            raise ValueError('readout: gain and offset must be finite')
        if share is not None and not 0.0 <= float(share) <= 1.0:
            raise ValueError(f'readout: share must be in [0, 1], got {share}')
        self.readout_gain_ = gain
        self.readout_offset_ = offset
        self.readout_share_ = None if share is None else float(share)

    def _compile(self):
        """Precompute the phase layout, emissions, finger read-out and banded transitions."""
        phases = self.submodel_phase_
        self.phase_sorted_ = bool(np.all(phases[1:] >= phases[:-1]))
        # State range of each phase (meaningful when the sub-models are sorted by phase).
        self.phase_state_bounds_ = np.searchsorted(self.state_phase_, np.arange(N_PHASES + 1))
        self._emissions = HandEmissions(
            self.means_, self.hand_covariances_, self.covariance_type, self.state_submodel_,
            self.state_phase_, self.submodel_length_,
            self.phase_state_bounds_ if self.phase_sorted_ else None)
        self._regression = FingerRegression(self.gains_, self.offsets_, self.gain_type,
                                            self.state_submodel_, self.submodel_start_)
        self._compile_transitions()

    def _compile_transitions(self):
        """Banded transitions from ``self_transition`` and ``exit_probability``."""
        self._transitions = BandedTransitions(
            self.transmat_, self.submodel_phase_, self.submodel_start_, self.submodel_length_,
            self.startprob_, self.self_transition, self.exit_probability)
        self.state_startprob_ = self._transitions.state_startprob

    def is_fitted(self):
        """Return True once ``fit`` or ``from_arrays`` has built the fitted attributes."""
        return hasattr(self, 'n_states_')

    def check_fitted(self):
        """
        Refuse an unfitted model.

        Raises
        ------
        ValueError: the model is not fitted yet.

        """
        if not self.is_fitted():
            raise ValueError('this HierarchicalHMM is not fitted yet: call fit() or '
                             'from_arrays() first')

    # ------------------------------------------------------------------ recursion kernels
    def start_probability(self):
        """Return a copy of the initial distribution over the S states (``state_startprob_``)."""
        self.check_fitted()
        return self.state_startprob_.copy()

    def predict_step(self, alpha):
        """Return the (S,) prediction ``alpha @ A`` of (S,) ``alpha`` without forming A."""
        return self._transitions.predict(alpha)

    def predict_rows(self, alphas):
        """Return the (B, S) predictions of (B, S) ``alphas``, one :meth:`predict_step` each."""
        return self._transitions.predict_rows(alphas)

    def emission_log_likelihood(self, h, states=None):
        """
        Log-density of the hand marginal of each state at one hand frame.

        Parameters
        ----------
        h
            (H,) finite hand features, or (B, H) for B frames at once.
        states
            optional int array of state indices (default: all S states).

        Returns
        -------
        (len(states),) or (S,) natural-log densities; (B, len(states)) or (B, S) for (B, H).

        """
        if states is None:
            return self._emissions.all_states(h)
        return self._emissions.some_states(h, states)

    def weighted_conditional_mean(self, h, weight, start=0):
        """
        Return the (F,) sum of (n,) ``weight`` times the finger means of a run of states.

        The run is states ``start .. start + n - 1`` at (H,) hand features ``h``; radians, not
        normalised by the weight sum (:meth:`FingerRegression.weighted_mean`).
        """
        return self._regression.weighted_mean(h, weight, start)

    def weighted_conditional_mean_rows(self, hand_frames, weights):
        """
        Return the (B, F) sums of (B, S) ``weights`` times all states' finger means.

        At (B, H) ``hand_frames``, one row per frame (:meth:`weighted_conditional_mean` of
        each row over all states); radians, not normalised by the weight sums.
        """
        return self._regression.weighted_mean_rows(hand_frames, weights)

    def conditional_means(self, h, states):
        """Return the (n, F) finger means ``offsets_ + gains_ @ h`` of n ``states`` (eq. 6)."""
        return self._regression.means(h, states)

    def sorted_by_phase(self):
        """
        Return the same model with its sub-models reordered by phase (stable).

        The recursion is equivariant under a reordering of sub-models, so an estimator may run
        on the sorted model and map indices back. Models trained by ``train`` are sorted
        already (chains are built phase by phase): then ``self`` is returned and nothing is
        copied; otherwise the per-state arrays are copied once (without ``covariances_``; the
        ridge read-out is carried over).

        Returns
        -------
        (model, submodel_order (K,), state_order (S,)): ``submodel_order[k]`` and
        ``state_order[j]`` are the original indices of the sorted model's sub-model k and
        state j.

        """
        self.check_fitted()
        if self.phase_sorted_:
            return self, np.arange(self.n_submodels_), np.arange(self.n_states_)
        order = np.argsort(self.submodel_phase_, kind='stable')
        states = np.concatenate([np.arange(self.submodel_start_[k],
                                           self.submodel_start_[k] + self.submodel_length_[k])
                                 for k in order])
        per_state = {'full': states, 'diag': states, 'tied': order, 'tied_phase': None}
        hand_index = per_state[self.covariance_type]
        hand_cov = (self.hand_covariances_ if hand_index is None
                    else np.take(self.hand_covariances_, hand_index, axis=0))
        gain_index = states if self.gain_type == 'state' else order
        model = HierarchicalHMM(**{**self.get_params(), 'store_covariances': False})
        model._set_fitted(
            transmat=self.transmat_, submodel_phase=self.submodel_phase_[order],
            submodel_cluster=self.submodel_cluster_[order],
            submodel_label=self.submodel_label_[order],
            submodel_length=self.submodel_length_[order],
            startprob=self.startprob_[order], means=np.take(self.means_, states, axis=0),
            covariances=None, hand_covariances=hand_cov,
            gains=np.take(self.gains_, gain_index, axis=0),
            offsets=np.take(self.offsets_, states, axis=0),
            readout_gain=self.readout_gain_, readout_offset=self.readout_offset_,
            readout_share=self.readout_share_)
        return model, order, states

    def dense_transmat(self):
        """Return the full (S, S) transition matrix (for tests and reference code only)."""
        self.check_fitted()
        return self._transitions.dense()

    # ------------------------------------------------------------------ serialisation
    def to_arrays(self):
        """
        Every hyperparameter and fitted array, as a dict of numpy arrays (no objects).

        The fields, dtypes and shapes are those of :mod:`~finger_synth.learn.model_schema`;
        ``phase_transitions`` is the validated ``transmat_``, ``exit_probability`` None is NaN.

        Returns
        -------
        dict name -> ndarray (float64, int64 or unicode str); ``from_arrays`` inverts it.

        """
        self.check_fitted()
        params = self.get_params()
        params['phase_transitions'] = self.transmat_
        if params['exit_probability'] is None:
            params['exit_probability'] = np.nan
        arrays = {field.name: np.array(params[field.name], dtype=field.dtype)
                  for field in HYPERPARAMETER_ARRAYS}
        # Every fitted field is the attribute of its name with the trailing '_'.
        fitted = {field.name: getattr(self, field.name + '_') for field in FITTED_ARRAYS}
        arrays.update((name, np.asarray(value)) for name, value in fitted.items()
                      if value is not None)
        return arrays

    @classmethod
    def from_arrays(cls, arrays):
        """
        Rebuild a fitted model from :meth:`to_arrays` output, validating everything.

        Parameters
        ----------
        arrays
            mapping name -> ndarray as produced by ``to_arrays``.

        Returns
        -------
        a fitted HierarchicalHMM.

        Raises
        ------
        ValueError: a missing field, wrong dtype, wrong shape or invalid value; the message
            starts with the field name (``hyperparameters`` for an invalid combination).

        """
        dims = {'P': N_PHASES}
        params = {name: value.item() if value.ndim == 0 else value for name, value in
                  read_arrays(HYPERPARAMETER_ARRAYS, arrays, dims).items()}
        if np.isnan(params['exit_probability']):
            params['exit_probability'] = None
        model = cls(**params)
        try:
            transmat = model._check_hyperparameters()
        except ValueError as error:
            raise ValueError(f'hyperparameters: {error}') from None
        fitted = read_arrays(FITTED_ARRAYS, arrays, dims, model.get_params())
        fitted['submodel_label'] = [str(x) for x in fitted['submodel_label']]
        model._set_fitted(transmat=transmat, **{'covariances': None, **fitted})
        return model
