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
The demo's PNG plots: finger angles against ground truth over time, and the latency histogram.

Drawn on bare matplotlib Figures with the Agg canvas (no pyplot state, no display needed).
"""

from finger_synth.motion.finger_angles import FINGER_JOINTS
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np

# The joints shown: the ones the corpus gestures move most, both hands.
SHOWN = (('right', 'index_mcp_flex'), ('right', 'middle_pip'), ('right', 'thumb_cmc_flex'),
         ('left', 'index_mcp_flex'), ('left', 'middle_pip'), ('left', 'thumb_cmc_flex'))
TRUTH_COLOUR = '#2a9d8f'
SYNTH_COLOUR = '#e76f51'


def _gesture_bands(axes, gestures, rate):
    for number, (true, _, start, end) in enumerate(gestures):
        axes.axvspan(start / rate, end / rate, color='0.93' if number % 2 else '0.88', lw=0)


def plot_angles(result, path, rate=30.0):
    """
    Write ``path`` (PNG): six finger joints over time, ground truth and synthesized.

    Labelled gestures are shaded, with their class names in the top row of panels.
    """
    figure = Figure(figsize=(11, 6.5), dpi=90)
    FigureCanvasAgg(figure)
    axes_grid = figure.subplots(3, 2, sharex=True)
    times = np.arange(result.n_frames) / rate
    for n, (side, joint) in enumerate(SHOWN):
        axes = axes_grid[n % 3, n // 3]
        column = FINGER_JOINTS.index(joint)
        _gesture_bands(axes, result.gestures, rate)
        axes.plot(times, np.degrees(result.truth[side][:, column]), color=TRUTH_COLOUR,
                  lw=1.4, label='ground truth')
        axes.plot(times, np.degrees(result.synthesized[side][:, column]), color=SYNTH_COLOUR,
                  lw=1.2, label='synthesized')
        prefix = 'rh_' if side == 'right' else 'lh_'
        axes.set_title(prefix + joint, fontsize=9)
        axes.set_ylabel('deg', fontsize=8)
        axes.tick_params(labelsize=8)
        if n % 3 == 0:
            for true, _, start, end in result.gestures:
                axes.text((start + end) / 2 / rate, 0.97, true.replace('_', ' '), fontsize=6,
                          ha='center', va='top', transform=axes.get_xaxis_transform())
    for axes in axes_grid[-1]:
        axes.set_xlabel('time in take (s)', fontsize=8)
    axes_grid[0, 0].legend(fontsize=7, loc='lower left')
    figure.suptitle(f'{result.take}: finger angles, ground truth vs synthesized '
                    f'(RMS error {result.error_rms_deg:.1f} deg over 40 joints)', fontsize=10)
    figure.tight_layout()
    figure.savefig(path)


def plot_latency(result, path):
    """Write ``path`` (PNG): the histogram of per-frame latency with median and p99 marked."""
    figure = Figure(figsize=(6.5, 4), dpi=90)
    FigureCanvasAgg(figure)
    axes = figure.subplots()
    latency = np.asarray(result.latency_ms, dtype=float)
    if latency.size:
        axes.hist(latency, bins=40, color='#264653')
        for value, name in ((result.latency_median_ms, 'median'),
                            (result.latency_p99_ms, 'p99')):
            axes.axvline(value, color=SYNTH_COLOUR, ls='--', lw=1.2)
            axes.text(value, axes.get_ylim()[1] * 0.95, f' {name} {value:.1f} ms',
                      color=SYNTH_COLOUR, fontsize=8, va='top')
    axes.set_xlabel('latency: bridge stamp -> JointState at the recorder (ms)', fontsize=9)
    axes.set_ylabel('frames', fontsize=9)
    axes.set_title(f'{result.take}: {latency.size} frames at {result.rate_hz:.1f} Hz',
                   fontsize=10)
    figure.tight_layout()
    figure.savefig(path)
