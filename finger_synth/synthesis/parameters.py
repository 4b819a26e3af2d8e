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
The synthesis node's parameters, and the SynthesisConfig their values make (no ROS here).

:data:`PARAMETERS` is the node's table ``{name: (default, description)}`` (the launch-file
tests and ``config/finger_synth.yaml`` are checked against it); :func:`config_from_parameters`
turns the declared values into a :class:`~finger_synth.synthesis.synthesizer.SynthesisConfig`,
and :func:`resolve_hands` decides which hands a model can give.
"""

import math

from finger_synth.learn.estimator import OUTPUT_MODES
from finger_synth.learn.model_file import load_model
from finger_synth.learn.readout_defaults import READOUT, regression_mode, REGRESSION_MODES
from finger_synth.learn.ridge_readout import UNLEARNED_BLEND
from finger_synth.motion.sides import HANDS
from finger_synth.synthesis.easing import Fallback, ShaperConfig
from finger_synth.synthesis.joint_limits import read_joint_limits
from finger_synth.synthesis.synthesizer import FingerSynthesizer, SynthesisConfig

# A status per body and frame cost as much as the JointState; a tenth of a second still shows
# phase and progress live, and mode changes go out at once whatever the rate.
STATUS_RATE = 10.0
# Lost bodies' fallback frames at most this often: 1e9 Hz ran the node's timer flat out.
MAX_FALLBACK_RATE = 1000.0

# An empty list is declared as an integer array without a value (rclpy cannot type an empty
# list; ROS parameter files give `[]` no type either).
PARAMETERS = {
    'model_path': ('', 'finger model file (.npz) written by finger_synth train; required'),
    'body_ids': ([], 'bodies to follow; empty or unset: every tracked body'),
    'max_bodies': (6, 'most bodies followed at once (one estimator set each)'),
    'hands': ('both', 'hands to synthesise: ' + ', '.join(sorted(HANDS))
              + " ('both' falls back to the hands the model has)"),
    'sensor_frame': ('kinect_sensor', 'TF frame the bridge publishes the skeleton under'),
    'frame_prefix': ('', 'prefix of the joint frames <prefix><snake_joint>_<body_id>'),
    'output_topic': ('/finger_joint_states', 'sensor_msgs/JointState output (all bodies)'),
    'per_body_topics': (False, 'also publish each body on <output_topic>/body_<id>'),
    'status_topic': ('/finger_synth/status', 'diagnostic_msgs/DiagnosticArray of the bodies'),
    'status_rate': (STATUS_RATE, 'status per body at most this often, and on every mode '
                    'change, Hz (0: every frame)'),
    # The read-out defaults are the evaluated ones (learn.readout_defaults.READOUT).
    'estimator_output': (READOUT['output'], 'finger read-out: ' + ', '.join(OUTPUT_MODES)),
    'estimator_regression': (regression_mode(READOUT['regression']),
                             'finger means moved by h_t: ' + ', '.join(REGRESSION_MODES)
                             + " (none: the states' own, state: per state, pooled: one gain)"),
    'switch_smoothing': (READOUT['smoothing'],
                         "estimator's smoothing across sub-model switches, frames"),
    'follow_time': (READOUT['follow_time'], "estimator's critically damped output follower, "
                    'frames (0: none)'),
    'follow_feedforward': (READOUT['follow_feedforward'],
                           "share 0..1 of the target's velocity fed forward into the follower"),
    'readout_blend': (READOUT['readout_blend'], "share 0..1 of the output from the model's "
                      'ridge read-out; -1: the share training learned for each hand '
                      f'({UNLEARNED_BLEND:g} when it learned none; 0 for a model without a ridge '
                      'read-out)'),
    'smoothing_time_constant': (0.0, 'exponential output smoothing, s (0: none)'),
    'fallback': ('ease', 'when input is lost or invalid: ' + ', '.join(f.value for f in Fallback)),
    'fallback_time_constant': (0.3, 'time constant of the ease to the relaxed pose, s'),
    'hold_time': (0.2, 'invalid input (NaN, missing joints) holds the output this long, s'),
    'incomplete_wait': (0.05, 'an incomplete frame waits this long for its other joints, s'),
    'lost_timeout': (0.25, 'a body not seen this long is lost: fallback frames, s'),
    'drop_timeout': (3.0, 'a body not seen this long is dropped with its estimators, s'),
    'restart_jump': (1.0, 'a stamp this far back is a bridge restart (reset), else dropped, s'),
    'fallback_rate': (30.0, 'rate of the fallback frames of lost bodies, Hz (at most 1000)'),
    'urdf_path': ('package://finger_synth/urdf/hands.urdf',
                  'hand URDF whose joint limits clip the output (empty: no clipping)'),
    'record_bag': ('', 'rosbag2 directory to record the output into (empty: none)'),
    'warn_period': (2.0, 'repeated warnings of one kind are summarised this often, s'),
}


def config_from_parameters(values: dict, hands: str, joint_limits: dict) -> SynthesisConfig:
    """
    Build the SynthesisConfig of the node's declared parameter values.

    Parameters
    ----------
    values
        ``{name: value}`` of every entry of :data:`PARAMETERS`.
    hands
        the hands to run with (``model.resolve_hands(values['hands'])``).
    joint_limits
        ``{joint name: (lower, upper)}`` radians read from ``urdf_path`` (empty: none).

    Raises
    ------
    ValueError
        a value out of range, naming the parameter.

    """
    if not 0 < values['fallback_rate'] <= MAX_FALLBACK_RATE:
        raise ValueError(f'fallback_rate must be > 0 and <= {MAX_FALLBACK_RATE:g} Hz, got '
                         f"{values['fallback_rate']}")
    if not 0 <= values['warn_period'] < math.inf:  # nan or < 0: every warning went out
        raise ValueError('warn_period must be a finite number >= 0 s, got '
                         f"{values['warn_period']}")
    shaper = ShaperConfig(fallback=values['fallback'],
                          fallback_time_constant=values['fallback_time_constant'],
                          smoothing_time_constant=values['smoothing_time_constant'],
                          hold_time=values['hold_time'])
    return SynthesisConfig(
        hands=hands, body_ids=tuple(values['body_ids']), max_bodies=values['max_bodies'],
        sensor_frame=values['sensor_frame'], frame_prefix=values['frame_prefix'],
        estimator_output=values['estimator_output'],
        estimator_regression=values['estimator_regression'],
        switch_smoothing=values['switch_smoothing'], follow_time=values['follow_time'],
        follow_feedforward=values['follow_feedforward'],
        readout_blend=values['readout_blend'], shaper=shaper,
        incomplete_wait=values['incomplete_wait'], lost_timeout=values['lost_timeout'],
        drop_timeout=values['drop_timeout'], restart_jump=values['restart_jump'],
        joint_limits=joint_limits)


class SetupError(ValueError):
    """A parameter value or model file the synthesis node cannot start with (named)."""


def synthesizer_from_parameters(values: dict, urdf_path: str):
    """
    Load the model, choose its hands, read the joint limits and build the synthesizer.

    Parameters
    ----------
    values
        ``{name: value}`` of every entry of :data:`PARAMETERS`.
    urdf_path
        the hand URDF file whose joint limits clamp the output ('' for none).

    Returns
    -------
    (FingerSynthesizer, note): ``note`` sentences for the log when ``hands`` fell back to
    the hands the model has or a hand runs without the ridge read-out, else None.

    Raises
    ------
    SetupError
        naming the parameter or the model file and what is wrong with it.

    """
    path = values['model_path']
    if not path:
        raise SetupError('parameter model_path is empty: give the model file from '
                         '`finger_synth train` (-p model_path:=model.npz)')
    try:
        model = load_model(path)
    except Exception as error:  # noqa: B902 - whatever the file holds, start-up says why
        raise SetupError(f'cannot load model_path {path!r}: {error}') from None
    try:
        limits = read_joint_limits(urdf_path) if urdf_path else {}
    except ValueError as error:
        raise SetupError(f'bad parameter urdf_path: {error}') from None
    try:
        hands, note = model.resolve_hands(values['hands'])
        config = config_from_parameters(values, hands, limits)
    except ValueError as error:
        raise SetupError(f'bad parameter: {error}') from None
    try:
        synthesizer = FingerSynthesizer(model, config)
    except Exception as error:  # noqa: B902 - a model the loader took can still be unusable
        raise SetupError(f'model_path {path!r} cannot be used: '
                         f'{type(error).__name__}: {error}') from None
    notes = [n for n in [note] + synthesizer.notes if n]
    return synthesizer, '; '.join(notes) or None
