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
Every corpus in one evaluation run: both generator styles, two seeds each, and real takes.

Settings must not be fitted to one corpus, so the suite generates every synthetic corpus
(:func:`default_corpora`: the default style ``joerg`` and the independent style ``solo`` of
:mod:`finger_synth.corpus.generator`, seeds 0 and 1), evaluates each with the labelled
protocol (leave one take out), evaluates each real take given (unlabelled, consecutive
blocks: ``blocks:K``), and gathers every method's figures of every entry into one table
(:func:`format_table`), one JSON document (:func:`write_suite`) and one PNG
(:func:`plot_suite`).

The evaluation itself is passed in: ``evaluate(data, protocol, report_path) -> report``
returns a REPORT.json dict of the evaluate command (the command builds it on
``python -m finger_synth evaluate``, so a protocol that command gains works here unchanged).
An entry whose evaluation raises :class:`EntrySkipped` is reported as skipped, with the
reason, and the others go on.
"""

import dataclasses
import json
from pathlib import Path
import sys
import time

from finger_synth.corpus.generator import generate_corpus, style_takes
from finger_synth.evaluation.report import format_figure, method_rows
from matplotlib.figure import Figure
import numpy as np

SUITE_FILE = 'SUITE.json'
TABLE_FILE = 'suite.txt'
PLOT_FILE = 'suite.png'
LABELLED_PROTOCOL = 'loo'
# Figures per method, in table order (the last four come with the blocks protocol's metrics).
METRICS = ('estimation_rate', 'finger_rmse_deg', 'finger_p95_deg', 'jerk_ratio',
           'finger_rmse_ratio', 'finger_corr', 'motion_ratio', 'lag_frames')


class EntrySkipped(Exception):
    """An entry that could not be evaluated; the message says why."""


@dataclasses.dataclass(frozen=True)
class SuiteCorpus:
    """
    One synthetic corpus of the suite.

    Attributes
    ----------
    style : str
        Generator style ('joerg', 'solo').
    seed : int
        Corpus seed.
    takes : tuple of TakeSpec, optional
        The takes; None gives the style's default layout.
    fps : float, optional
        Frame rate; None gives the style's.

    """

    style: str
    seed: int
    takes: tuple = None
    fps: float = None

    @property
    def name(self):
        """Return the entry's name, e.g. ``'joerg-seed0'``."""
        return f'{self.style}-seed{self.seed}'


def default_corpora(styles=('joerg', 'solo'), seeds=(0, 1)):
    """Return the full suite's corpora: every style at every seed, default layouts."""
    return [SuiteCorpus(style, int(seed)) for style in styles for seed in seeds]


def reduced_corpora(styles=('joerg', 'solo'), seeds=(0, 1)):
    """
    Return tiny corpora of the same styles and seeds (2 protocol takes; 12 solo takes).

    Solo takes hold one gesture each: 12 give each of its 6 classes two takes, so that leaving
    one out still leaves the class in training (with 6, every rate read 0).
    """
    sizes = {'joerg': {'n_takes': 2, 'n_freeform': 0}, 'solo': {'n_takes': 12}}
    return [SuiteCorpus(style, int(seed), tuple(style_takes(style, **sizes[style])), 30.0)
            for style in styles for seed in seeds]


@dataclasses.dataclass(frozen=True)
class SuiteEntry:
    """
    One evaluation of the suite.

    Attributes
    ----------
    name : str
        Row name in the table ('joerg-seed0', a real take's file stem).
    kind : str
        'synthetic' (generated, labelled) or 'real' (given, unlabelled).
    data : pathlib.Path
        Folder of takes with labels.csv, or one BVH file.
    protocol : str
        The evaluate protocol ('loo', 'blocks:4').
    corpus : SuiteCorpus, optional
        What to generate into ``data`` first (synthetic entries).

    """

    name: str
    kind: str
    data: Path
    protocol: str
    corpus: SuiteCorpus = None


def plan(work_dir, corpora, real_mocap=None, real_blocks=4):
    """
    Return the suite's entries: the corpora under ``work_dir``, then each real take.

    Parameters
    ----------
    work_dir : str or os.PathLike
        Corpora go to ``work_dir/<name>/``.
    corpora : list of SuiteCorpus
        The synthetic corpora.
    real_mocap : str or os.PathLike, optional
        A BVH file or a folder of them (unlabelled); each take is one entry.
    real_blocks : int
        K of the blocks protocol for the real takes.

    """
    work = Path(work_dir)
    entries = [SuiteEntry(c.name, 'synthetic', work / c.name, LABELLED_PROTOCOL, c)
               for c in corpora]
    if real_mocap is not None:
        real = Path(real_mocap)
        files = sorted(real.glob('*.bvh')) if real.is_dir() else [real]
        if not files or not all(f.is_file() for f in files):
            raise ValueError(f'{real}: no BVH takes there')
        entries += [SuiteEntry(f.stem, 'real', f, f'blocks:{int(real_blocks)}') for f in files]
    return entries


def method_figures(report):
    """Return ``{method: {metric: value or None}}`` of one REPORT.json dict, ours first."""
    return {name: {m: figures.get(m) for m in METRICS} for name, figures in method_rows(report)}


def run_suite(entries, evaluate, work_dir, progress=True):
    """
    Generate and evaluate every entry; return the suite document.

    Parameters
    ----------
    entries : list of SuiteEntry
        From :func:`plan`.
    evaluate : callable
        ``evaluate(data, protocol, report_path) -> dict`` (REPORT.json); raises
        :class:`EntrySkipped` when it cannot evaluate the entry.
    work_dir : str or os.PathLike
        Reports go to ``work_dir/reports/<name>.json``.
    progress : bool
        One line per step on stderr.

    Returns
    -------
    dict
        ``entries``: per entry its name, kind, data, protocol, report path, seconds and
        ``methods`` (:func:`method_figures`), or ``skipped`` with the reason;
        ``worst_case`` per kind ('synthetic', 'real'; :func:`worst_case`); ``seconds``.

    """
    started = time.perf_counter()
    reports = Path(work_dir) / 'reports'
    reports.mkdir(parents=True, exist_ok=True)
    rows = []
    for k, entry in enumerate(entries):
        entry_start = time.perf_counter()
        row = {'name': entry.name, 'kind': entry.kind, 'data': str(entry.data),
               'protocol': entry.protocol}
        if entry.corpus is not None:
            corpus = entry.corpus
            row.update(style=corpus.style, seed=corpus.seed)
            _progress(progress, f'[{k + 1}/{len(entries)}] {entry.name}: generating')
            paths = generate_corpus(entry.data, seed=corpus.seed, progress=False,
                                    takes=corpus.takes, fps=corpus.fps, style=corpus.style)
            row['takes'] = len(paths)
        _progress(progress, f'[{k + 1}/{len(entries)}] {entry.name}: evaluating '
                            f'({entry.protocol})')
        report_path = reports / f'{entry.name}.json'
        try:
            report = evaluate(entry.data, entry.protocol, report_path)
        except EntrySkipped as reason:
            row['skipped'] = str(reason)
            _progress(progress, f'[{k + 1}/{len(entries)}] {entry.name}: skipped: {reason}')
        else:
            row['report'] = str(report_path)
            row['methods'] = method_figures(report)
            row['gestures'] = sum(r.get('gestures', 0) for r in report.get('per_take', []))
        row['seconds'] = round(time.perf_counter() - entry_start, 1)
        rows.append(row)
        _progress(progress, f'[{k + 1}/{len(entries)}] {entry.name}: done in '
                            f'{row["seconds"]:.0f} s')
    document = {'entries': rows, 'metrics': list(METRICS)}
    document['worst_case'] = {kind: worst_case(document, kind) for kind in ('synthetic', 'real')}
    document['seconds'] = round(time.perf_counter() - started, 1)
    return document


# Per metric, how a worse value is told: lower, higher, further from 0 (a lag either way),
# or further from 1 by ratio.
_WORSE = {'estimation_rate': 'lower', 'finger_rmse_deg': 'higher', 'finger_p95_deg': 'higher',
          'jerk_ratio': 'ratio', 'finger_rmse_ratio': 'higher', 'finger_corr': 'lower',
          'motion_ratio': 'ratio', 'lag_frames': 'absolute'}


def worst_case(suite, kind=None):
    """
    Return each method's worst figure of every metric over the evaluated entries.

    The defaults must hold up on every corpus, so this is the row to compare methods by:
    the lowest rate and correlation, the highest errors, the lag furthest from 0, the jerk
    and motion ratios furthest from 1 (by ratio, either way).

    Parameters
    ----------
    suite
        the suite document of :func:`run_suite`.
    kind
        only entries of this kind ('synthetic', 'real'); None: all.

    Returns
    -------
    ``{method: {metric: value or None}}``.

    """
    out = {}
    for row in suite['entries']:
        if kind is not None and row.get('kind') != kind:
            continue
        for method, figures in row.get('methods', {}).items():
            worst = out.setdefault(method, dict.fromkeys(METRICS))
            for metric, value in figures.items():
                if value is None:
                    continue
                known, rule = worst[metric], _WORSE[metric]
                if rule == 'ratio':
                    distance = abs(np.log(max(value, 1e-300)))
                    keep = known is None or distance > abs(np.log(max(known, 1e-300)))
                elif rule == 'absolute':
                    keep = known is None or abs(value) > abs(known)
                else:
                    keep = known is None or (value < known if rule == 'lower' else value > known)
                if keep:
                    worst[metric] = value
    return out


def _cell(metric, value):
    if metric == 'estimation_rate':
        return format_figure(None if value is None else 100 * value, '%.1f %%')
    return format_figure(value, '%.3g' if metric == 'jerk_ratio' else '%.2f')


_HEADINGS = {'estimation_rate': 'rate', 'finger_rmse_deg': 'rmse_deg', 'finger_p95_deg': 'p95_deg',
             'jerk_ratio': 'jerk', 'finger_rmse_ratio': 'rmse/mean', 'finger_corr': 'corr',
             'motion_ratio': 'motion', 'lag_frames': 'lag'}


def format_table(suite):
    """
    Return one text table: a row per entry and method, a column per metric present.

    Below the entries, the ``worst <kind>`` rows of :func:`worst_case` per kind of entry
    ('synthetic', 'real') that has two or more evaluated entries.
    """
    rows = [r for r in suite['entries'] if 'methods' in r]
    shown = [m for m in METRICS
             if any(f.get(m) is not None for r in rows for f in r['methods'].values())]
    name_width = max([len('worst synthetic')] + [len(r['name']) for r in suite['entries']])
    method_width = max([len('method')] + [len(n) for r in rows for n in r['methods']])
    line = '%-*s %-*s' + ' %10s' * len(shown)
    lines = [line % ((name_width, 'corpus', method_width, 'method')
                     + tuple(_HEADINGS[m] for m in shown))]
    for row in suite['entries']:
        if 'methods' not in row:
            lines.append('%-*s skipped: %s' % (name_width, row['name'], row['skipped']))
            continue
        for method, figures in row['methods'].items():
            lines.append(line % ((name_width, row['name'], method_width, method)
                                 + tuple(_cell(m, figures.get(m)) for m in shown)))
    for kind in ('synthetic', 'real'):
        if sum(1 for r in rows if r.get('kind') == kind) < 2:
            continue
        for method, figures in worst_case(suite, kind).items():
            lines.append(line % ((name_width, 'worst ' + kind, method_width, method)
                                 + tuple(_cell(m, figures.get(m)) for m in shown)))
    return '\n'.join(lines)


def plot_suite(suite, path):
    """
    Write bars of every method's estimation rate and finger RMSE per entry as a PNG.

    Parameters
    ----------
    suite
        the suite document of :func:`run_suite`.
    path
        output PNG path.

    Returns
    -------
    True if written (False when no entry has figures).

    """
    rows = [r for r in suite['entries'] if 'methods' in r]
    if not rows:
        return False
    methods = list(dict.fromkeys(m for r in rows for m in r['methods']))
    panels = [('estimation_rate', 'estimation rate (%)', 100.0),
              ('finger_rmse_deg', 'finger RMSE (deg)', 1.0)]
    figure = Figure(figsize=(2.0 + 1.6 * len(rows), 7.0), dpi=110)
    width = 0.8 / len(methods)
    positions = np.arange(len(rows))
    for k, (metric, label, factor) in enumerate(panels):
        axes = figure.add_subplot(2, 1, k + 1)
        for i, method in enumerate(methods):
            values = [r['methods'].get(method, {}).get(metric) for r in rows]
            heights = [np.nan if v is None else v * factor for v in values]
            axes.bar(positions + (i - (len(methods) - 1) / 2) * width, heights, width,
                     label=method)
        axes.set_xticks(positions, [r['name'] for r in rows])
        axes.set_ylabel(label)
        axes.grid(axis='y', alpha=0.3)
    # Headroom above 100 % keeps the legend off the bars.
    figure.axes[0].set_ylim(0, 135)
    figure.axes[0].legend(fontsize=7, ncol=3, loc='upper center')
    figure.axes[0].set_title('every corpus in one run (%s)' % ', '.join(
        sorted({r['protocol'] for r in rows})))
    figure.tight_layout()
    figure.savefig(path)
    return True


def write_suite(suite, out_dir):
    """
    Write SUITE.json, suite.txt and suite.png into ``out_dir``; return the paths written.

    Parameters
    ----------
    suite
        the suite document of :func:`run_suite`.
    out_dir
        output folder (created).

    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [out / SUITE_FILE, out / TABLE_FILE]
    with open(written[0], 'w', encoding='utf-8') as stream:
        json.dump(suite, stream, indent=1)
        stream.write('\n')
    written[1].write_text(format_table(suite) + '\n', encoding='utf-8')
    if plot_suite(suite, out / PLOT_FILE):
        written.append(out / PLOT_FILE)
    return written


def _progress(enabled, message):
    if enabled:
        print('evaluate-suite: ' + message, file=sys.stderr, flush=True)
