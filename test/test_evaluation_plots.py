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

"""The three evaluation figures are written as readable PNGs."""

from finger_synth.evaluation import plots
import numpy as np
from PIL import Image


def _is_png_with_ink(path, min_size):
    with Image.open(path) as png:
        assert png.format == 'PNG'
        image = np.asarray(png.convert('RGBA'))
    assert image.shape[0] >= min_size[0] and image.shape[1] >= min_size[1]
    # Something was drawn: many distinct colours, not a blank canvas.
    return len(np.unique(image.reshape(-1, image.shape[-1]), axis=0)) > 20


def test_three_figures(tmp_path):
    rng = np.random.default_rng(6)
    classes = ['attention', 'large', 'small', 'ok']
    confusion = np.eye(4) * 0.75 + 0.25 / 4
    plots.plot_confusion(confusion, classes, tmp_path / 'confusion.png', 'rate 81 %')
    assert _is_png_with_ink(tmp_path / 'confusion.png', (300, 300))

    times = np.arange(300) / 30
    errors = {'finger_synth': rng.uniform(2, 6, 300), 'mean_pose': rng.uniform(8, 12, 300)}
    plots.plot_error_over_time(times, errors, [('ok', 1.0, 3.0), ('small', 5.0, 7.5)],
                               tmp_path / 'error.png', 'take_01')
    assert _is_png_with_ink(tmp_path / 'error.png', (300, 800))

    names = ['rh_thumb_mcp', 'rh_index_mcp_flex', 'rh_middle_pip', 'rh_other']
    truth = np.sin(times[:60, None] + np.arange(4))
    plots.plot_gesture_angles(times[:60], truth + 0.1, truth, names,
                              tmp_path / 'angles.png', 'ok, right hand')
    assert _is_png_with_ink(tmp_path / 'angles.png', (200, 800))
