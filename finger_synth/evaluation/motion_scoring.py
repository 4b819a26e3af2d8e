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
How synthesized finger motion moves with the truth: correlation, motion ratio, lag.

Issue 10's figures for takes without gesture labels, and on labelled corpora too:
:func:`motion_figures` of one held-out stretch (per take), :func:`motion_summary` of a
method's per-take rows (the report), and :func:`best_lag` behind the lag. Shapes (T,
n_finger) radians throughout.
"""

import numpy as np


# A joint "moves" on a held-out take when the captured angle's standard deviation there is
# above this (radians, 1 degree): the correlation and motion ratio of a joint the capture
# holds still measure only noise.
MOVING_STD_RAD = np.radians(1.0)
# Cross-correlation lags searched for lag_frames, frames either side (1 s at 30 fps).
MAX_LAG_FRAMES = 30
# Below this standard deviation (radians) an output joint counts as constant (a mean pose
# tiled over frames still has a rounding-level spread).
CONSTANT_STD_RAD = 1e-9


def _finite_rows(estimated, truth):
    keep = np.all(np.isfinite(estimated), axis=1) & np.all(np.isfinite(truth), axis=1)
    return estimated[keep], truth[keep]


def best_lag(estimated, truth, max_lag=MAX_LAG_FRAMES):
    """
    Return the lag (frames) at which one output joint best correlates with the truth.

    Parameters
    ----------
    estimated : array_like, shape (T,)
        The output angle, radians.
    truth : array_like, shape (T,)
        The captured angle on the same frames, radians.
    max_lag : int
        Lags ``-max_lag .. max_lag`` frames are searched.

    Returns
    -------
    int or None
        Positive when the output follows the truth late (output at t + lag best matches
        truth at t); None when either series is constant.

    """
    estimated = np.asarray(estimated, dtype=float) - np.mean(estimated)
    truth = np.asarray(truth, dtype=float) - np.mean(truth)
    if not (np.std(estimated) > CONSTANT_STD_RAD and np.std(truth) > CONSTANT_STD_RAD):
        return None
    n = len(truth)
    best, best_value = None, -np.inf
    for lag in range(-min(max_lag, n - 2), min(max_lag, n - 2) + 1):
        if lag >= 0:
            a, b = estimated[lag:], truth[:n - lag]
        else:
            a, b = estimated[:n + lag], truth[-lag:]
        # Normalised per overlap so that short overlaps at large lags are not favoured.
        denominator = np.linalg.norm(a) * np.linalg.norm(b)
        value = float(np.dot(a, b) / denominator) if denominator > 0 else -np.inf
        if value > best_value:
            best, best_value = lag, value
    return best


def motion_figures(estimated, truth, min_std=MOVING_STD_RAD, max_lag=MAX_LAG_FRAMES):
    """
    Return how the output moves with the truth on one held-out stretch.

    Parameters
    ----------
    estimated : array_like, shape (T, n_finger)
        The output, radians.
    truth : array_like, shape (T, n_finger)
        The captured fingers on the same frames, radians.
    min_std : float
        A joint moves when the truth's standard deviation exceeds this (radians).
    max_lag : int
        Lags searched for the cross-correlation, frames either side.

    Returns
    -------
    dict
        ``finger_corr`` (mean Pearson correlation over the moving joints; a constant output
        joint counts 0), ``motion_ratio`` (mean over the moving joints of the output's
        standard deviation over the truth's), ``lag_frames`` (median over the moving joints
        whose output moves of the best cross-correlation lag, :func:`best_lag`),
        ``moving_joints``. The figures are None when no joint moves (or, for the lag, none of
        the output joints moves either). Rows with a non-finite angle are left out.

    """
    estimated, truth = _finite_rows(np.asarray(estimated, float), np.asarray(truth, float))
    result = {'finger_corr': None, 'motion_ratio': None, 'lag_frames': None,
              'moving_joints': 0}
    if len(truth) < 3:
        return result
    truth_std = truth.std(axis=0)
    moving = np.flatnonzero(truth_std > min_std)
    result['moving_joints'] = int(len(moving))
    if not len(moving):
        return result
    output_std = estimated.std(axis=0)
    correlations, lags = [], []
    for j in moving:
        if output_std[j] > CONSTANT_STD_RAD:
            correlations.append(float(np.corrcoef(estimated[:, j], truth[:, j])[0, 1]))
            lag = best_lag(estimated[:, j], truth[:, j], max_lag)
            if lag is not None:
                lags.append(lag)
        else:
            correlations.append(0.0)
    result['finger_corr'] = float(np.mean(correlations))
    output_std[output_std <= CONSTANT_STD_RAD] = 0.0
    result['motion_ratio'] = float(np.mean(output_std[moving] / truth_std[moving]))
    result['lag_frames'] = float(np.median(lags)) if lags else None
    return result


def _weighted_mean(rows, key):
    pairs = [(row[key], row['frames']) for row in rows if row.get(key) is not None]
    if not pairs:
        return None
    values, weights = np.array(pairs, dtype=float).T
    return float(np.sum(values * weights) / np.sum(weights)) if np.sum(weights) > 0 else None


def motion_summary(rows):
    """
    Combine per-take rows into the report's motion figures.

    Parameters
    ----------
    rows : list of dict
        Per-take rows with ``frames``, ``finger_rmse_deg``, and optionally
        ``reference_rmse_deg``, ``finger_corr``, ``motion_ratio``, ``lag_frames``.

    Returns
    -------
    dict
        ``finger_rmse_ratio`` (pooled RMS error over the pooled RMS error of the reference,
        the mean pose of each take's own fold), ``finger_corr`` and ``motion_ratio``
        (frame-weighted means over the takes), ``lag_frames`` (median over the takes); None
        where no take has the figure.

    """
    paired = [row for row in rows if row.get('reference_rmse_deg') is not None
              and row.get('finger_rmse_deg') is not None]
    ratio = None
    if paired:
        error = sum(row['frames'] * row['finger_rmse_deg'] ** 2 for row in paired)
        reference = sum(row['frames'] * row['reference_rmse_deg'] ** 2 for row in paired)
        ratio = float(np.sqrt(error / reference)) if reference > 0 else None
    lags = [row['lag_frames'] for row in rows if row.get('lag_frames') is not None]
    return {'finger_rmse_ratio': ratio,
            'finger_corr': _weighted_mean(rows, 'finger_corr'),
            'motion_ratio': _weighted_mean(rows, 'motion_ratio'),
            'lag_frames': float(np.median(lags)) if lags else None}
