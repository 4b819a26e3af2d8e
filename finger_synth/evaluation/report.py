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

"""Text tables and PNG figures of an evaluation report (REPORT.json)."""

from pathlib import Path

from finger_synth.evaluation import plots
from finger_synth.evaluation import scoring
from finger_synth.evaluation.motion_scoring import motion_summary
from finger_synth.motion.finger_angles import joint_names
import numpy as np

# Paper figures, section 6.2, for the table's reference rows.
PAPER_RATE = 0.74
JOERG_RATE = 0.80


def method_rows(report):
    """Return ``[(method name, figures dict), ...]`` of a REPORT.json dict, ours first."""
    rows = [(report.get('method', 'finger_synth'), report)]
    rows += list(report.get('baselines', {}).items())
    return rows


# Below this a figure prints as '~0': a mean pose's jerk ratio of 5e-28 is rounding, not data.
NEGLIGIBLE = 1e-6


def format_figure(value, pattern):
    """
    Return a table cell: '-' for None, '~0' for a nonzero below NEGLIGIBLE, else ``pattern``.

    Every figure table (evaluate's, the suite's) formats through this, so one figure reads
    the same in each.
    """
    if value is None:
        return '-'
    if value != 0 and abs(value) < NEGLIGIBLE:
        return '~0'
    return pattern % value


def format_rate_table(report):
    """Return the rate table: every method's rate, RMS and p95 degrees and jerk ratio."""
    header = ('method', 'rate', 'rmse_deg', 'p95_deg', 'jerk_ratio')
    lines = ['%-24s %9s %9s %9s %11s' % header]
    for name, figures in method_rows(report):
        rate = figures.get('estimation_rate')
        lines.append('%-24s %9s %9s %9s %11s' % (
            name, format_figure(rate * 100 if rate is not None else None, '%.1f %%'),
            format_figure(figures.get('finger_rmse_deg'), '%.2f'),
            format_figure(figures.get('finger_p95_deg'), '%.2f'),
            format_figure(figures.get('jerk_ratio'), '%.3g')))
    lines.append('%-24s %7.1f %%   (paper, section 6.2)'
                 % ('paper as reported', PAPER_RATE * 100))
    lines.append('%-24s %7.1f %%   (offline; as the paper reports it)'
                 % ('Joerg et al. 2012', JOERG_RATE * 100))
    if report.get('hand_votes'):
        lines.append('rate: hand votes %s (REPORT.json decision_rule)'
                     % ('weighted by engagement' if report['hand_votes'] == 'engagement'
                        else 'added unweighted'))
    return '\n'.join(lines)


def _take_figures(rows):
    """Pool per-take rows of one source take (blocks): RMS over frames, the motion figures."""
    frames = sum(row['frames'] for row in rows)
    rmse = [row for row in rows if row.get('finger_rmse_deg') is not None]
    pooled = (np.sqrt(sum(row['frames'] * row['finger_rmse_deg'] ** 2 for row in rmse)
                      / sum(row['frames'] for row in rmse)) if rmse else None)
    return dict(motion_summary(rows), finger_rmse_deg=pooled, frames=frames)


def format_motion_table(report):
    """
    Return the finger-motion table: every method's error and how its output moves.

    One block per method: the overall row, then one row per source take (a take cut into
    ``blocks:K`` pools its blocks) when there are several. Columns: RMS error in degrees,
    the ratio to the mean pose of the same fold, mean correlation with the truth and
    standard-deviation ratio over the moving joints, the median best lag in frames.
    """
    header = ('method / take', 'rmse_deg', 'vs_mean', 'corr', 'motion', 'lag_fr')
    lines = ['%-34s %9s %8s %7s %7s %7s' % header]

    def line(name, figures):
        lines.append('%-34s %9s %8s %7s %7s %7s' % (
            name[:34], format_figure(figures.get('finger_rmse_deg'), '%.2f'),
            format_figure(figures.get('finger_rmse_ratio'), '%.3f'),
            format_figure(figures.get('finger_corr'), '%.3f'),
            format_figure(figures.get('motion_ratio'), '%.3f'),
            format_figure(figures.get('lag_frames'), '%.1f')))

    for name, figures in method_rows(report):
        line(name, figures)
        rows = figures.get('per_take') or []
        sources = sorted({row.get('source', row['take']) for row in rows})
        if len(sources) > 1:
            for source in sources:
                line('  ' + source, _take_figures(
                    [row for row in rows if row.get('source', row['take']) == source]))
    return '\n'.join(lines)


def format_confusion(report):
    """Return our confusion matrix as text, per cent of each true class."""
    classes = report['classes']
    confusion = report.get('confusion')
    if confusion is None:
        return ''
    width = max(6, max(len(c) for c in classes[:]) if classes else 6)
    short = [c[:6] for c in classes]
    lines = ['confusion (%s, %% of true class; rows true, columns estimated)'
             % report.get('method', 'finger_synth'),
             ' ' * width + ' ' + ' '.join('%6s' % s for s in short) + '  unassigned']
    unassigned = report.get('unassigned') or [0.0] * len(classes)
    for name, row, left in zip(classes, confusion, unassigned):
        lines.append('%-*s ' % (width, name) + ' '.join('%6.0f' % (v * 100) for v in row)
                     + '  %6.0f' % (left * 100))
    return '\n'.join(lines)


def _pick_take(report, outputs):
    """Return the held-out take shown in the time plots: the one with most gestures."""
    taken = {name for name, _ in outputs}
    rows = [row for row in report.get('per_take', []) if row['take'] in taken]
    if not rows:
        return sorted(taken)[0]
    return max(rows, key=lambda row: (row['gestures'], row['take']))['take']


def write_plots(report, takes, outputs, directory):
    """
    Write confusion.png, error_over_time.png and gesture_angles.png into ``directory``.

    Parameters
    ----------
    report
        the evaluation report.
    takes
        the evaluated takes (for labels).
    outputs
        dict (take, side) -> {method: fingers (T', 20), '_truth', '_frames'}.
    directory
        output folder (created).

    Returns
    -------
    list of written paths.

    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    if report.get('confusion') is not None:
        path = directory / 'confusion.png'
        rate = report.get('estimation_rate') or 0.0
        plots.plot_confusion(report['confusion'], report['classes'], path,
                             '%s: estimation rate %.0f %% (%s)'
                             % (report.get('method', 'finger_synth'), rate * 100,
                                report.get('protocol') or 'cross-validation'))
        written.append(path)
    if not outputs:
        return written
    name = _pick_take(report, outputs)
    sides = [side for take, side in outputs if take == name]
    take = next(t for t in takes if t.name == name)
    first = outputs[(name, sides[0])]
    frames = first['_frames']
    times = frames / 30.0
    methods = [m for m in first if not m.startswith('_')]
    errors = {}
    for method in methods:
        estimated = np.concatenate([outputs[(name, s)][method] for s in sides], axis=1)
        truth = np.concatenate([outputs[(name, s)]['_truth'] for s in sides], axis=1)
        errors[method] = scoring.per_frame_error_deg(estimated, truth)
    gestures = scoring.gestures_from_frame_labels(name, take.labels)
    spans = [(g.label, g.start / 30.0, g.end / 30.0) for g in gestures]
    path = directory / 'error_over_time.png'
    plots.plot_error_over_time(times, errors, spans, path,
                               'finger error along held-out take %s (%s)'
                               % (name, ' + '.join(sides)))
    written.append(path)
    if gestures:
        side = 'right' if 'right' in sides else sides[0]
        gesture = gestures[len(gestures) // 2]
        inside = (frames >= gesture.start) & (frames < gesture.end)
        ours = outputs[(name, side)][methods[0]][inside]
        truth = outputs[(name, side)]['_truth'][inside]
        path = directory / 'gesture_angles.png'
        plots.plot_gesture_angles(times[inside], ours, truth, joint_names(side), path,
                                  '%s, %s hand, take %s: %s against captured'
                                  % (gesture.label, side, name, methods[0]))
        written.append(path)
    return written
