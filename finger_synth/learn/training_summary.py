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

"""The training summary as people read it: the paper's table 1, and the closing lines."""

import json

from finger_synth.learn.ridge_readout import UNLEARNED_BLEND


def format_table1(summary):
    """
    Render the summary like the paper's table 1: segments and clusters per phase and hand.

    Parameters
    ----------
    summary : dict
        ``model.metadata['summary']``.

    Returns
    -------
    str

    """
    lines = [f'{"hand":<6} {"phase":<6} {"segments":>8} {"clusters":>8}']
    for side, hand in summary['hands'].items():
        for row in hand['phases']:
            lines.append(f'{side:<6} {row["phase"]:<6} {row["segments"]:>8} '
                         f'{row["clusters"]:>8}')
        lines.append(f'{side:<6} {"all":<6} {hand["segments"]:>8} {hand["clusters"]:>8}')
    return '\n'.join(lines)


def format_summary(summary):
    """Return the closing summary: takes, frames, table 1, states, learned ridge shares, time."""
    states = ', '.join(f'{side} {hand["states"]}' for side, hand in summary['hands'].items())
    lines = [f'takes: {summary["takes"]}, frames: {summary["frames"]}',
             format_table1(summary),
             f'frame-states: {states}']
    shares = summary.get('readout_share') or {}
    if shares:
        unsplit = ('- (the takes do not split into its folds; readout_blend -1 reads '
                   f'{UNLEARNED_BLEND:g})')
        lines.append('ridge share (learned): ' + ', '.join(
            f'{side} {unsplit if share is None else f"{share:.2f}"}'
            for side, share in shares.items()))
    lines.append(f'training time: {summary["seconds"]:.1f} s')
    if 'load_seconds' in summary:
        lines[-1] += (f' (reading and projecting the takes {summary["load_seconds"]:.1f} s, '
                      f'model {summary["train_seconds"]:.1f} s)')
    return '\n'.join(lines)


def summary_json(summary):
    """Return the summary as pretty JSON text."""
    return json.dumps(summary, indent=2, sort_keys=True)
