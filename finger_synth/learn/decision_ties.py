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
The likeliest phase or sub-model, with ties that rounding cannot break.

A hand's own filter and the batched step (and numpy versions among themselves) sum the same
posterior in other orders, so they agree to the last bits only. Where two phases carry the
same mass by construction (the start distribution after a restart, a symmetric model), a
plain ``argmax`` would pick whichever rounding favoured; here both pick the first.
"""

import math

import numpy as np

# Scores within this share of the largest one tie; far above rounding (1e-16), far below any
# difference a decision should follow.
TIE = 1e-9


def first_maximum(scores):
    """
    Return the index of the first score that ties with the largest, along the last axis.

    Parameters
    ----------
    scores
        (..., N) posteriors or log-scores; -inf for candidates that are out. A NaN wins,
        the first one of its row (as numpy's argmax has it), in both paths.

    Returns
    -------
    (...) int indices (an int for 1-D input).

    """
    scores = np.asarray(scores, dtype=float)
    if scores.ndim == 1:
        # A hand's filter, every frame: argmax first, then only the scores before it can tie.
        best = int(scores.argmax())
        top = scores[best]
        if best == 0 or not math.isfinite(top):
            return best
        earlier = scores[:best] >= top - TIE * abs(top)
        return int(earlier.argmax()) if earlier.any() else best
    top = scores.max(axis=-1, keepdims=True)
    # A +inf top makes NaN here (inf - inf), which fmin passes over for the top itself.
    threshold = np.fmin(top - TIE * np.abs(top), top)
    chosen = (scores >= threshold).argmax(axis=-1)
    broken = np.isnan(top[..., 0])  # max propagates NaN, and NaN compares false
    if broken.any():
        chosen = np.where(broken, np.isnan(scores).argmax(axis=-1), chosen)
    return chosen
