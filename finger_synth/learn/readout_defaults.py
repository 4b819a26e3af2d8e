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
The read-out finger_synth ships: one set of FingerEstimator options for every user.

The evaluation's ``finger_synth`` method (:data:`finger_synth.evaluation.methods.OURS_ESTIMATOR`)
and the synthesis node's parameter defaults are both this dict, so that what the README's
tables measure is what a user runs. FingerEstimator's own keyword defaults stay the exact
recursion of the paper's read-out (no follower), which the estimator's tests pin down.

The node names the regression by a word, since a ROS parameter has one type:
:data:`REGRESSION_MODES` maps it to FingerEstimator's ``regression`` value; the ridge share
is a number, :data:`LEARNED_BLEND` (-1) standing for the share the model learned.
"""

from finger_synth.learn.ridge_readout import LEARNED_BLEND, learned_blend

# Chosen across the generated corpora of both styles and the real takes (README, evaluation):
# the posterior-weighted mean over all states (with training's class-pure sub-models,
# split_labels, it had a lower error than the likeliest sub-model's states alone on three of
# the four corpora and on both real takes), their plain finger means (the per-state
# regression on h_t passed sensor jitter through its gains: three times the jerk for no
# accuracy), no switch smoothing (the follower bounds the jerk of a switch on its own; the
# one-frame smoothing it replaced cost a frame of lag on the joerg corpora and 0.07 to 0.09
# deg on all four, for 0.05 and 0.11 deg on the real takes), a critically damped follower with
# full feed-forward (it bounds the jerk of each step and follows a ramp without lag), and the
# share of the output from the ridge read-out that training learned for the model by
# cross-validation on its own takes (LEARNED_BLEND; learn.readout_share: lower error than the
# fixed 0.4 before on both real takes and all four generated corpora).
READOUT = {'output': 'mixture', 'smoothing': 0.0, 'regression': False,
           'follow_time': 3.0, 'follow_feedforward': 1.0, 'readout_blend': LEARNED_BLEND}

REGRESSION_MODES = {'none': False, 'state': True, 'pooled': 'pooled'}


def usable_readout(hhmm, options: dict) -> tuple[dict, str | None]:
    """
    Return the FingerEstimator options a model can run, and why they differ (or None).

    A model trained without the ridge read-out (``readout_ridge`` None, or a file written
    before it existed) cannot blend it: it runs with ``readout_blend`` 0 instead of failing,
    since everything else it estimates is still right. A read-out trained before its share
    was learned runs :data:`LEARNED_BLEND` as the fixed share shipped then
    (:func:`~finger_synth.learn.ridge_readout.learned_blend`).

    Parameters
    ----------
    hhmm
        the hand's fitted HierarchicalHMM.
    options
        FingerEstimator keyword options, e.g. :data:`READOUT`.

    """
    blend = options.get('readout_blend', 0)
    wanted = blend > 0 or blend == LEARNED_BLEND
    if wanted and getattr(hhmm, 'readout_gain_', None) is None:
        return (dict(options, readout_blend=0.0),
                'the model has no ridge read-out (trained without readout_ridge): '
                'readout_blend 0')
    if blend == LEARNED_BLEND and getattr(hhmm, 'readout_share_', None) is None:
        return (dict(options, readout_blend=learned_blend(hhmm)),
                'the model has no learned ridge share (readout_share_folds 0, takes too few '
                f'to split, or a file from before): readout_blend {learned_blend(hhmm):g}')
    return dict(options), None


def regression_mode(value) -> str:
    """
    Return the word of :data:`REGRESSION_MODES` for a FingerEstimator ``regression`` value.

    Raises
    ------
    ValueError
        for a value FingerEstimator does not take.

    """
    for word, option in REGRESSION_MODES.items():
        if value is option or (isinstance(value, str) and value == option):
            return word
    raise ValueError(f'regression: expected one of {tuple(REGRESSION_MODES.values())}, '
                     f'got {value!r}')
