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
The demo animation: the performer's arms, and both hands, ground truth beside synthesized.

Layout of a frame: the upper body seen from the sensor (left), then one row per hand with
the ground-truth fingers and the synthesized fingers side by side, drawn in a palm frame
fixed to the wrist (an oblique view of the back of the hand, so both curl and spread show);
the synthesized panel keeps the truth as a faint shadow. Each frame names the time, the
labelled gesture and, per hand, the estimated phase and gesture.
"""

from dataclasses import dataclass
import sys

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np
from PIL import Image

TRUTH_COLOUR = '#2a9d8f'
SYNTH_COLOUR = '#e76f51'
SHADOW_COLOUR = '#d0d0d0'
BODY_COLOUR = '#264653'


@dataclass
class AnimationData:
    """
    Everything one animation shows, at the take's 30 Hz frames (F of them).

    Attributes
    ----------
    take : str
        name shown in the title.
    times : np.ndarray (F,)
        seconds from the start of the take.
    body : dict
        polylines from :meth:`finger_synth.demo.poses.PoseBuilder.body`, (F, P, 3) metres.
    screen : np.ndarray (2, 3)
        rows: world directions of the screen's right and up for the body view.
    truth, synthesized : dict
        side -> :class:`finger_synth.demo.poses.HandPose`.
    true_label : list of str (F,)
        labelled gesture per frame ('' between gestures).
    phase, label : dict
        side -> list of str (F,), the estimator's phase ('P1'..'P5' or '') and gesture.

    """

    take: str
    times: np.ndarray
    body: dict
    screen: np.ndarray
    truth: dict
    synthesized: dict
    true_label: list
    phase: dict
    label: dict


def oblique(points, azimuth_deg=-55.0, elevation_deg=35.0):
    """
    Project palm-frame points (..., 3) orthographically onto a view plane (..., 2).

    Axes of the input: along the fingers, across the palm, back-of-hand normal; the view
    looks at the back of the hand from the little-finger side and above.
    """
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    return np.stack([-np.sin(az) * x + np.cos(az) * y,
                     -np.cos(az) * np.sin(el) * x - np.sin(az) * np.sin(el) * y
                     + np.cos(el) * z], axis=-1)


class _HandArtist:
    def __init__(self, axes, colour, linewidth):
        self.fingers = [axes.plot([], [], '-o', color=colour, lw=linewidth, ms=2.5)[0]
                        for _ in range(5)]
        self.palm = axes.plot([], [], '-', color=colour, lw=linewidth * 0.8)[0]

    def update(self, pose, i):
        view = oblique(pose.chains[i])
        for line, chain in zip(self.fingers, view):
            line.set_data(chain[:, 0], chain[:, 1])
        palm = oblique(pose.palm[i])
        palm = np.vstack([palm, palm[:1]])
        self.palm.set_data(palm[:, 0], palm[:, 1])


def _hand_limits(poses):
    points = np.concatenate([oblique(p.chains).reshape(-1, 2) for p in poses])
    low, high = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    centre, half = (low + high) / 2, (high - low).max() / 2 * 1.1 + 1e-3
    return (centre[0] - half, centre[0] + half), (centre[1] - half, centre[1] + half)


class AnimationRenderer:
    """
    Draw frames of :class:`AnimationData` with matplotlib (Agg, no display needed).

    Parameters
    ----------
    data
        the animation content.
    size
        figure size in inches (width, height).
    dpi
        dots per inch; the frame is ``size * dpi`` pixels.

    """

    def __init__(self, data, size=(9.6, 5.4), dpi=80):
        self.data = data
        # A bare Figure on an Agg canvas: no pyplot, no display, no global state.
        self.figure = Figure(figsize=size, dpi=dpi)
        self.canvas = FigureCanvasAgg(self.figure)
        grid = self.figure.add_gridspec(2, 3, width_ratios=[1.2, 1, 1], left=0.02, right=0.98,
                                        bottom=0.02, top=0.86, wspace=0.05, hspace=0.22)
        self.title = self.figure.suptitle('', fontsize=11, y=0.975)
        body_axes = self.figure.add_subplot(grid[:, 0])
        self._setup_body(body_axes)
        self.hands = {}
        limits = _hand_limits(list(data.truth.values()) + list(data.synthesized.values()))
        for row, side in enumerate(('right', 'left')):
            truth_axes = self.figure.add_subplot(grid[row, 1])
            synth_axes = self.figure.add_subplot(grid[row, 2])
            for axes in (truth_axes, synth_axes):
                axes.set_xlim(*limits[0])
                axes.set_ylim(*limits[1])
                axes.set_aspect('equal')
                axes.set_xticks([])
                axes.set_yticks([])
            shadow = _HandArtist(synth_axes, SHADOW_COLOUR, 2.5)
            truth = _HandArtist(truth_axes, TRUTH_COLOUR, 2.0)
            synth = _HandArtist(synth_axes, SYNTH_COLOUR, 2.0)
            truth_title = truth_axes.set_title('', fontsize=9, color=TRUTH_COLOUR)
            synth_title = synth_axes.set_title('', fontsize=9, color=SYNTH_COLOUR)
            self.hands[side] = (truth, synth, shadow, truth_title, synth_title)
        # Blitting: the static background is drawn once; each frame redraws only the
        # artists that move (five times faster than a full draw).
        self.animated = [a for axes in self.figure.axes for a in axes.lines + axes.texts]
        self.animated += [self.title] + [h[k] for h in self.hands.values() for k in (3, 4)]
        for artist in self.animated:
            artist.set_animated(True)
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.figure.bbox)

    def _setup_body(self, axes):
        screen = self.data.screen
        views = {name: line @ screen.T for name, line in self.data.body.items()}
        points = np.concatenate([v.reshape(-1, 2) for v in views.values()])
        low, high = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
        centre, half = (low + high) / 2, (high - low).max() / 2 * 1.1 + 1e-3
        axes.set_xlim(centre[0] - half, centre[0] + half)
        axes.set_ylim(centre[1] - half, centre[1] + half)
        axes.set_aspect('equal')
        axes.set_xticks([])
        axes.set_yticks([])
        axes.set_title('arms (sensor view)', fontsize=9, color=BODY_COLOUR)
        self.body_views = views
        self.body_lines = {name: axes.plot([], [], '-o', color=BODY_COLOUR, lw=2.5, ms=3)[0]
                           for name in views}
        self.wrist_marks = {side: axes.plot([], [], 'o', ms=9, mfc='none', mew=1.5,
                                            color=SYNTH_COLOUR)[0]
                            for side in ('left', 'right') if side in views}

    def draw(self, i):
        """Draw frame ``i`` and return it as an (H, W, 3) uint8 image."""
        data = self.data
        for name, line in self.body_lines.items():
            line.set_data(self.body_views[name][i, :, 0], self.body_views[name][i, :, 1])
        for side, mark in self.wrist_marks.items():
            wrist = self.body_views[side][i, -1]
            mark.set_data([wrist[0]], [wrist[1]])
        true_label = data.true_label[i] or '-'
        self.title.set_text(f'{data.take}   t = {data.times[i]:5.2f} s   '
                            f'gesture (labelled): {true_label}')
        for side, (truth, synth, shadow, truth_title, synth_title) in self.hands.items():
            truth.update(data.truth[side], i)
            shadow.update(data.truth[side], i)
            synth.update(data.synthesized[side], i)
            truth_title.set_text(f'{side} hand: ground truth')
            phase = data.phase[side][i] or '-'
            label = data.label[side][i] or '-'
            synth_title.set_text(f'synthesized: phase {phase}, gesture {label}')
        self.canvas.restore_region(self.background)
        for artist in self.animated:
            self.figure.draw_artist(artist)
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()


def render_animation(data, path, fps=10.0, step=3, max_frames=None, png_path=None,
                     png_frame=None, size=(9.6, 5.4), dpi=80, progress=True):
    """
    Render the animation to a GIF (and optionally one frame to a PNG).

    Parameters
    ----------
    data
        AnimationData at 30 Hz.
    path
        GIF file to write.
    fps
        frames per second of the GIF.
    step
        take every ``step``-th 30 Hz frame (3 with fps 10 keeps real time).
    max_frames
        stop after this many GIF frames (None: the whole take).
    png_path
        also write one frame there (the README picture).
    png_frame
        30 Hz frame index of that picture (default: the middle of the take).
    size
        figure size, inches.
    dpi
        dots per inch.
    progress
        report progress on stderr.

    Returns
    -------
    int: the number of GIF frames written.

    """
    renderer = AnimationRenderer(data, size, dpi)
    indices = list(range(0, len(data.times), max(1, int(step))))
    if max_frames is not None:
        indices = indices[:int(max_frames)]
    images = []
    for n, i in enumerate(indices):
        images.append(renderer.draw(i))
        if progress and (n % 50 == 0 or n == len(indices) - 1):
            print(f'[demo] animation: frame {n + 1}/{len(indices)}', file=sys.stderr,
                  flush=True)
    # A small shared palette keeps the GIF small and the encoding fast (Pillow directly:
    # imageio's default per-frame quantiser is three times slower here).
    palette = Image.fromarray(images[len(images) // 2]).quantize(48)
    frames = [Image.fromarray(image).quantize(palette=palette, dither=Image.Dither.NONE)
              for image in images]
    frames[0].save(path, save_all=True, append_images=frames[1:],
                   duration=int(round(1000.0 / fps)), loop=0)
    if png_path is not None:
        frame = len(data.times) // 2 if png_frame is None else int(png_frame)
        Image.fromarray(renderer.draw(frame)).save(png_path, optimize=True)
    return len(images)
