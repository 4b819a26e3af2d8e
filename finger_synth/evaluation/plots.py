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
PNG figures of an evaluation, drawn off-screen (matplotlib's object API, no pyplot).

* :func:`plot_confusion`: the confusion matrix, rows true class, columns estimated, cells
  in per cent of the row.
* :func:`plot_error_over_time`: per-frame finger error (degrees) of several methods along
  one take, labelled gestures shaded and named.
* :func:`plot_gesture_angles`: synthesized against ground-truth angles of a few finger
  joints over one gesture.
"""

from matplotlib.figure import Figure
import numpy as np

# Joints shown by plot_gesture_angles: one per finger, the ones that move most in gestures.
DEFAULT_JOINTS = ('thumb_mcp', 'index_mcp_flex', 'middle_pip', 'ring_mcp_flex',
                  'little_mcp_flex', 'index_mcp_abd')


def plot_confusion(confusion, classes, path, title='Estimation rate'):
    """
    Write the confusion matrix as a PNG.

    Parameters
    ----------
    confusion
        (C, C) rates 0..1, rows true class, columns estimated class.
    classes
        list (C,) of class names.
    path
        output PNG path.
    title
        figure title (the overall rate is a good one).

    """
    confusion = np.asarray(confusion, dtype=float)
    size = 1.0 + 0.75 * len(classes)
    figure = Figure(figsize=(size + 1.5, size), dpi=110)
    axes = figure.add_subplot()
    image = axes.imshow(confusion * 100, cmap='Blues', vmin=0, vmax=100)
    for i in range(confusion.shape[0]):
        for j in range(confusion.shape[1]):
            value = confusion[i, j] * 100
            if value >= 0.5:
                axes.text(j, i, '%.0f' % value, ha='center', va='center', fontsize=9,
                          color='white' if value > 60 else 'black')
    axes.set_xticks(range(len(classes)), classes, rotation=45, ha='right')
    axes.set_yticks(range(len(classes)), classes)
    axes.set_xlabel('estimated class')
    axes.set_ylabel('true class')
    axes.set_title(title)
    figure.colorbar(image, ax=axes, label='% of the true class')
    figure.tight_layout()
    figure.savefig(path)


def plot_error_over_time(times, errors, gestures, path, title=''):
    """
    Write per-frame finger error of several methods along one take as a PNG.

    Parameters
    ----------
    times
        (T,) seconds.
    errors
        dict method name -> (T,) per-frame RMS error in degrees.
    gestures
        list of (label, start time s, end time s) to shade.
    path
        output PNG path.
    title
        figure title (e.g. the take's name).

    """
    figure = Figure(figsize=(10, 4.4), dpi=110)
    axes = figure.add_subplot()
    for k, (label, start, end) in enumerate(gestures):
        axes.axvspan(start, end, color='0.9' if k % 2 else '0.82', zorder=0)
        axes.text((start + end) / 2, 1.0, label, transform=axes.get_xaxis_transform(),
                  ha='center', va='bottom', fontsize=8)
    for name, values in errors.items():
        axes.plot(times, values, label=name, linewidth=1.2 if name == 'finger_synth' else 0.8)
    axes.set_xlabel('time (s)')
    axes.set_ylabel('finger error, RMS over joints (deg)')
    axes.set_ylim(bottom=0)
    axes.set_xlim(times[0] if len(times) else 0, times[-1] if len(times) else 1)
    axes.legend(loc='upper center', bbox_to_anchor=(0.5, -0.16), fontsize=8,
                ncol=min(len(errors), 6), frameon=False)
    axes.set_title(title, pad=14)
    figure.tight_layout()
    figure.savefig(path)


def plot_gesture_angles(times, estimated, truth, joint_names, path, title='',
                        joints=DEFAULT_JOINTS):
    """
    Write synthesized against ground-truth angles of a few joints over one gesture.

    Parameters
    ----------
    times
        (T,) seconds.
    estimated
        (T, n_finger) radians, the synthesized angles.
    truth
        (T, n_finger) radians, the captured angles.
    joint_names
        list (n_finger,) of joint names (with or without an lh_/rh_ prefix).
    path
        output PNG path.
    title
        figure title (e.g. take, class and hand).
    joints
        which joints to show (unprefixed names; missing ones are left out).

    """
    bare = [name.split('_', 1)[1] if name[:3] in ('lh_', 'rh_') else name
            for name in joint_names]
    shown = [bare.index(name) for name in joints if name in bare] or list(range(
        min(6, len(bare))))
    columns = 3
    rows = (len(shown) + columns - 1) // columns
    figure = Figure(figsize=(10, 2.6 * rows + 0.6), dpi=110)
    for k, index in enumerate(shown):
        axes = figure.add_subplot(rows, columns, k + 1)
        axes.plot(times, np.degrees(truth[:, index]), color='black', label='captured')
        axes.plot(times, np.degrees(estimated[:, index]), color='tab:orange', linestyle='--',
                  label='synthesized')
        axes.set_title(bare[index], fontsize=9)
        axes.tick_params(labelsize=8)
        if k % columns == 0:
            axes.set_ylabel('deg', fontsize=8)
        if k == 0:
            axes.legend(fontsize=7)
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    figure.savefig(path)
