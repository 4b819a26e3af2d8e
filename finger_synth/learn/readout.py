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
Read-out pieces of the online estimator that stand on their own.

:func:`pooled_regression`: one finger-on-hand gain shared by every state (the ``'pooled'``
regression of :class:`~finger_synth.learn.estimator.FingerEstimator`); :class:`SwitchSmoother`:
the decaying offset after a switch of its ``smoothing`` option; :class:`CriticalFollower`:
the critically damped output follower of its ``follow_time`` option.
"""

import math

import numpy as np

# (1 + r) exp(-r) < 1e-12 beyond this: the smoothing offset is dropped.
_SETTLED_RATIO = 32.0


class SwitchSmoother:
    """
    Critically damped decay of the output offset after a switch (no added latency).

    On a switch of the likeliest sub-model (or the first valid frame after missing ones) the
    offset ``offset_0 = y_{t-1} - target_t`` between the previous output and the new target is
    carried and decays as ``y_{t+k-1} = target_{t+k-1} + offset_0 (1 + k / tau) exp(-k / tau)``
    for k = 1, 2, ... with ``tau = time_constant`` frames (0: no smoothing); the target itself
    is never delayed.
    """

    def __init__(self, time_constant):
        """Store ``time_constant`` (frames, >= 0) and start with no history."""
        self.time_constant = float(time_constant)
        self.previous = None  # the last output, (F,) radians
        self.reentry = False  # set by a missing frame: the next valid one starts a decay
        self._offset = None
        self._since_switch = 0

    def update(self, target, switched):
        """
        Return the (F,) output for this frame's (F,) ``target`` (radians).

        ``switched``: the likeliest sub-model differs from the previous frame's.
        """
        if self.time_constant > 0 and self.previous is not None and (switched or self.reentry):
            self._offset = self.previous - target
            # Decay starts on the switch frame itself: the output already moves toward the
            # new target, so the smoother never holds a frame.
            self._since_switch = 1
        self.reentry = False
        output = target
        if self._offset is not None:
            ratio = self._since_switch / self.time_constant
            output = target + self._offset * ((1 + ratio) * math.exp(-ratio))
            self._since_switch += 1
            if ratio > _SETTLED_RATIO:
                self._offset = None
        self.previous = output
        return output.copy()


class CriticalFollower:
    """
    Critically damped second-order follower of a vector signal, with velocity feed-forward.

    ``y'' = w^2 (x - y) + 2 w (f x' - y')`` with ``w = 1 / time_constant`` per frame and
    ``f = feedforward``, solved exactly over each frame for a target moving linearly from its
    previous value to the new one. A step of the target becomes a curve of bounded jerk
    (overshoot about 13.5 % of the step with ``f = 1``, none with ``f = 0``); a ramp is
    followed ``2 (1 - f) time_constant`` frames late. The estimator's sub-model switches make
    its target a staircase; this turns the stairs into motion a hand can make.
    """

    def __init__(self, time_constant, feedforward=0.0):
        """Store ``time_constant`` (frames, > 0) and ``feedforward`` (0..1)."""
        if not time_constant > 0:
            raise ValueError(f'follow_time must be > 0 frames, got {time_constant}')
        if not 0.0 <= feedforward <= 1.0:
            raise ValueError(f'follow_feedforward must be in [0, 1], got {feedforward}')
        self.rate = 1.0 / float(time_constant)
        self.feedforward = float(feedforward)
        self.position = None
        self._velocity = None
        self._target = None

    def update(self, target):
        """
        Advance one frame toward ``target`` and return the output.

        Parameters
        ----------
        target
            (F,) this frame's target (radians).

        Returns
        -------
        (F,) the follower's output; the first call returns ``target`` itself.

        """
        target = np.asarray(target, dtype=float)
        if self.position is None:
            self.position = target.copy()
            self._velocity = np.zeros_like(target)
            self._target = target.copy()
            return target.copy()
        self.position, self._velocity = _follow_step(self.position, self._velocity,
                                                     self._target, target, self.rate,
                                                     self.feedforward)
        self._target = target.copy()
        return self.position.copy()

    def hold(self):
        """Stop where the output is (a held frame): no velocity, the target is the output."""
        self._velocity = np.zeros_like(self.position)
        self._target = self.position.copy()
        return self.position.copy()


def _follow_step(position, velocity, previous, target, w, feedforward):
    """
    One frame of :class:`CriticalFollower`: the new (position, velocity), arrays (..., F).

    ``previous`` and ``target`` are the last frame's and this frame's targets, ``w`` the rate
    per frame; the target moves linearly between them over the frame.
    """
    ramp = target - previous
    # Under a ramp the error e = y - x settles to ``settled``; z = e - settled decays
    # critically: z(t) = (z0 + (z0' + w z0) t) exp(-w t).
    settled = -2.0 * (1.0 - feedforward) * ramp / w
    z = position - previous - settled
    z_rate = velocity - ramp
    kick = z_rate + w * z
    decay = math.exp(-w)
    return target + settled + (z + kick) * decay, ramp + (z_rate - w * kick) * decay


def follow_many(followers, targets):
    """
    :meth:`CriticalFollower.update` of several followers of one time constant at once.

    Parameters
    ----------
    followers
        B CriticalFollowers of equal ``rate`` and ``feedforward``.
    targets
        (B, F) this frame's targets (radians), one row per follower.

    Returns
    -------
    (B, F) outputs; row b is exactly ``followers[b].update(targets[b])`` (the same operations
    element by element), and each follower's state moves as that call would move it.

    """
    targets = np.array(targets, dtype=float)
    if any(f.position is None for f in followers):
        return np.array([f.update(t) for f, t in zip(followers, targets)])
    first = followers[0]
    position, velocity = _follow_step(
        np.array([f.position for f in followers]), np.array([f._velocity for f in followers]),
        np.array([f._target for f in followers]), targets, first.rate, first.feedforward)
    for b, follower in enumerate(followers):
        follower.position = position[b]
        follower._velocity = velocity[b]
        follower._target = targets[b]
    return position.copy()


def pooled_regression(hhmm):
    """
    One finger-on-hand regression shared by every state, from the model's own statistics.

    The gain is that of the Gaussian with the moments of the equal-weight mixture of all the
    states: covariance = the spread of the states' means plus their mean joint covariance,
    ``G = C_fh C_hh^-1`` (the regression of the fingers on h over the training frames the
    states summarise). Each state keeps its own means, so a state's output is
    ``mu_f_j + G (h - mu_h_j)``: where the posterior is sure this is the state's finger mean
    moved by how the hand differs from the state's; where it is spread over many states it
    tends to that one regression. Per-state gains (eq. 6) fitted on a cluster's few aligned
    frames overfit on motion the training did not contain; one gain fitted on all states
    does not.

    Parameters
    ----------
    hhmm
        a fitted HierarchicalHMM.

    Returns
    -------
    gain : np.ndarray, shape (F, H)
    offsets : np.ndarray, shape (S, F)
        ``mu_f_j - G mu_h_j`` per state (radians), so a state's output is ``offsets_j + G h``.

    """
    n_hand = int(hhmm.n_hand_features)
    means = hhmm.means_
    spread = means - means.mean(axis=0)
    covariance = spread.T @ spread / len(means)
    if hhmm.covariances_ is not None:
        covariance += hhmm.covariances_.mean(axis=0)
    else:
        # Without stored joint covariances: the hand block from the hand covariances and
        # the cross block from the gains (G_j = S_fh_j S_hh_j^-1, so S_fh_j = G_j S_hh_j).
        hand = np.asarray(hhmm.hand_covariances_, dtype=np.float64)
        owner = {'full': np.arange(hhmm.n_states_), 'diag': np.arange(hhmm.n_states_),
                 'tied': hhmm.state_submodel_, 'tied_phase': hhmm.state_phase_}
        hand = hand[owner[hhmm.covariance_type]]
        if hand.ndim == 2:
            hand = hand[:, :, None] * np.eye(n_hand)
        gains = hhmm.gains_ if hhmm.gain_type == 'state' else \
            hhmm.gains_[hhmm.state_submodel_]
        covariance[:n_hand, :n_hand] += hand.mean(axis=0)
        cross = np.einsum('sfh,shk->fk', gains, hand) / len(means)
        covariance[n_hand:, :n_hand] += cross
    gain = np.linalg.solve(covariance[:n_hand, :n_hand], covariance[n_hand:, :n_hand].T).T
    return gain, means[:, n_hand:] - means[:, :n_hand] @ gain.T
