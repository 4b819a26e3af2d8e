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
What the node and graph tests share: a model file, node processes, waiting, the oracle.

The oracle is the core estimator on the same frames, which the node must reproduce.

A plain module (not a conftest): the tests import what they use from it, by name.
"""

from pathlib import Path
import time

from finger_synth.evaluation.synthetic import make_synthetic_hhmm
from finger_synth.learn.feature_streams import HandFeatureStream
from finger_synth.learn.features import HandFeatureSpec
from finger_synth.learn.model import FingerModel
from finger_synth.learn.model_file import save_model
from finger_synth.learn.readout_defaults import READOUT, usable_readout
from finger_synth.motion.finger_angles import joint_names
from finger_synth.synthesis.joint_limits import read_joint_limits
from finger_synth.tools.graph_runner import start_node_process, stop_node_process
import numpy as np

REPO = Path(__file__).resolve().parents[1]
SIDES = ('left', 'right')


def write_synthetic_model(path: Path) -> Path:
    """
    Write a model of synthetic HHMM chains (5 sub-models x 8 states a hand) to ``path``.

    A real HierarchicalHMM per hand, seeded (left 0, right 1), with the package's joint
    names: for tests of the nodes, not of the model's accuracy. Returns ``path``.
    """
    spec = HandFeatureSpec()
    model = FingerModel(
        hands={side: make_synthetic_hhmm(5, 8, n_hand=spec.n_features, seed=seed)
               for seed, side in enumerate(SIDES)},
        feature_spec=spec.to_dict(), joint_names={side: joint_names(side) for side in SIDES})
    save_model(model, path)
    return path


def start_logged_node(module: str, log_path: Path, params: dict | None = None,
                      params_file: Path | None = None):
    """
    Start a node process in the repository, its output into ``log_path``.

    The process inherits conftest's ROS environment; ``process.log`` is the open log file,
    closed by :func:`stop_logged_node`.
    """
    log = open(log_path, 'w')
    process = start_node_process(module, log, params,
                                 [params_file] if params_file is not None else [], cwd=REPO)
    process.log = log
    return process


def stop_logged_node(process) -> None:
    """Stop a process from :func:`start_logged_node` (SIGINT, then SIGKILL) and close its log."""
    stop_node_process(process)
    process.log.close()


def wait_for(predicate, timeout: float = 10.0, interval: float = 0.02) -> bool:
    """Call ``predicate`` every ``interval`` s until it is true (True) or ``timeout`` s pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return False


def spin_until(executor, predicate, timeout: float = 5.0) -> bool:
    """Spin ``executor`` until ``predicate`` is true or ``timeout`` s pass; return predicate()."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not predicate():
        executor.spin_once(timeout_sec=0.01)
    return predicate()


def core_estimates(model, frames, sides=SIDES, output=READOUT['output'], clip_names=None):
    """
    Run the core estimator on ``frames`` as the node should, without the node's machinery.

    Parameters
    ----------
    model
        the FingerModel the node runs.
    frames
        SensorFrames of one body, in order, as the node sees them (e.g. rebuilt from TF).
    sides
        hands, in the node's output order.
    output
        the estimator's read-out (``estimator_output``).
    clip_names
        the output's joint names: clip to the package URDF's limits, as the node does with
        its default ``urdf_path`` (None: no clipping).

    Returns
    -------
    (n_frames, 20 * len(sides)) finger joint angles, radians.

    """
    spec = HandFeatureSpec.from_dict(model.feature_spec)
    columns = []
    for side in sides:
        stream = HandFeatureStream(side, spec)
        # The node's defaults are the evaluated read-out (as far as the model has it).
        options, _ = usable_readout(model.hands[side], dict(READOUT, output=output))
        estimator = model.estimator(side, **options)
        columns.append(np.array([estimator.filter(stream.update(f)).fingers for f in frames]))
    out = np.concatenate(columns, axis=1)
    if clip_names is None:
        return out
    limits = read_joint_limits(REPO / 'urdf' / 'hands.urdf')
    return np.clip(out, [limits[n][0] for n in clip_names], [limits[n][1] for n in clip_names])
