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

r"""
finger_synth_graph: run bridge, synthesis and recorder as separate processes over DDS.

The stand-in for ``ros2 launch`` where launch is not installed: the same executables with the
same parameter files the launch files use (every ``config/*.yaml`` that has a section for the
node, or for ``/**``), plus overrides. Children share this process's environment (ROS domain,
discovery range), their output is forwarded line by line with a ``[name]`` prefix, and the
runner stops them with SIGTERM (then SIGINT, then SIGKILL) when its duration is over (with a
recorder, counted from the first recorded message), when it gets SIGINT/SIGTERM itself, or
when any child dies: every node stops on SIGTERM as cleanly as on SIGINT, and a child still
importing its modules ends on SIGTERM without the KeyboardInterrupt traceback SIGINT would
print. Exit code 0 when every child ran until the stop and ended cleanly; 1 when one died
early or ended with an error, or when, with a duration, a recorder recorded nothing within
``STARTUP_TIMEOUT_S``.

Example::

    finger_synth_graph --model model.npz --duration 20 --record out/joint_states.jsonl \\
        --bridge-param source:=simulated
"""

import argparse
import dataclasses
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

import yaml

# Exit codes of a child that we stopped ourselves and that count as clean.
CLEAN_EXITS = (0, -signal.SIGINT, -signal.SIGTERM, 128 + signal.SIGINT, 128 + signal.SIGTERM)
STOP_GRACE = 5.0  # seconds a child gets after SIGTERM, then again after SIGINT
# How long a graph may take to record its first JointState (a loaded 2-core machine needs a
# while to import rclpy three times).
STARTUP_TIMEOUT_S = 60.0


@dataclasses.dataclass
class ChildSpec:
    """One process of the graph: a name for the logs, a module to run, its ROS arguments."""

    name: str
    module: str
    node_name: str
    params_files: list
    overrides: list

    def command(self) -> list:
        """Return the argv that starts the node with this interpreter."""
        args = [sys.executable, '-m', self.module, '--ros-args']
        for path in self.params_files:
            args += ['--params-file', str(path)]
        for override in self.overrides:
            args += ['-p', override]
        return args


def start_node_process(module: str, log, params: dict | None = None, params_files=(),
                       cwd=None) -> subprocess.Popen:
    """
    Start one node as ``python -m module --ros-args ...`` with its output into ``log``.

    Parameters
    ----------
    module
        the node's module, e.g. ``'finger_synth.nodes.finger_synth_node'``.
    log
        open file (or descriptor) that receives the child's stdout and stderr.
    params
        ``{name: value}`` overrides, passed as ``-p name:=value`` in this order.
    params_files
        parameter files, passed before the overrides.
    cwd
        the child's working directory (default: this process's).

    The child inherits this process's environment as it is (ROS domain, discovery range).

    """
    name = module.rsplit('.', 1)[-1]
    overrides = [f'{key}:={value}' for key, value in (params or {}).items()]
    child = ChildSpec(name, module, name, list(params_files), overrides)
    return subprocess.Popen(child.command(), stdout=log, stderr=subprocess.STDOUT,
                            env=dict(os.environ), cwd=cwd)


def stop_node_process(process: subprocess.Popen, timeout: float = 10.0) -> int:
    """Stop a node process with SIGINT (a clean rclpy shutdown), SIGKILL after ``timeout`` s."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    return process.returncode


def default_config_dir() -> Path:
    """Return the package's config folder: the source tree's when run from one, else share/."""
    source = Path(__file__).resolve().parents[2] / 'config'
    if source.is_dir():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('finger_synth')) / 'config'
    except (ImportError, LookupError, OSError, ValueError):
        return source


def params_files_for(node_name: str, config_dir) -> list:
    """
    Return the parameter files in ``config_dir`` that configure ``node_name``, sorted by name.

    A file counts when its top level has a key ``node_name`` (with or without a leading
    slash) or ``/**``. Raises ValueError naming a file that is not valid YAML.
    """
    return [path for path in sorted(Path(config_dir).glob('*.yaml'))
            if _node_sections(node_name, _read_yaml(path))]


def _read_yaml(path: Path):
    try:
        return yaml.safe_load(path.read_text(encoding='utf-8'))
    except yaml.YAMLError as error:
        raise ValueError(f'{path}: not valid YAML: {error}') from None


def _node_sections(node_name: str, data) -> list:
    # The top-level sections of one parameter file that apply to node_name, in file order.
    if not isinstance(data, dict):
        return []
    return [section for key, section in data.items() if key in (node_name, '/' + node_name, '/**')]


def configured_parameter(node_name: str, name: str, params_files):
    """
    Return the value the parameter files give ``node_name``'s ``name`` (the last wins), or None.

    Raises ValueError naming a file that is not valid YAML.
    """
    value = None
    for path in params_files:
        for section in _node_sections(node_name, _read_yaml(Path(path))):
            parameters = section.get('ros__parameters') if isinstance(section, dict) else None
            if isinstance(parameters, dict) and name in parameters:
                value = parameters[name]
    return value


def last_override(overrides, name: str) -> str | None:
    """Return the value of the last ``name:=value`` in ``overrides`` (as ROS takes it), or None."""
    values = [value for key, _, value in (o.partition(':=') for o in overrides) if key == name]
    return values[-1] if values else None


def model_is_given(synthesis: ChildSpec) -> bool:
    """Return True when ``synthesis`` gets a non-empty model_path (override, else its files)."""
    # graph_children puts --model's override before --synth-param's.
    override = last_override(synthesis.overrides, 'model_path')
    if override is not None:
        return bool(override)
    return bool(configured_parameter(synthesis.node_name, 'model_path', synthesis.params_files))


def model_problem(options: 'GraphOptions', synthesis: ChildSpec) -> str | None:
    """
    Return why the synthesis node's model_path is no file, naming where it came from, or None.

    Checked before any process starts: the node found out only after the bridge (and the
    recorder) had started, and the graph ended with 'synthesis exited early with code 1'.
    A relative path is taken from this process's folder, as the children are started in it.
    """
    given = last_override(options.synth_params, 'model_path')
    if given is not None:  # --synth-param's come after --model's
        path, named = given, f'--synth-param model_path:={given}'
    elif options.model:
        path, named = options.model, f'--model {options.model}'
    else:
        path = str(configured_parameter(synthesis.node_name, 'model_path',
                                        synthesis.params_files) or '')
        named = f'model_path {path} of the parameter files'
    if not path or os.path.isfile(path):
        return None
    return f'{named}: ' + ('not a file' if os.path.exists(path) else 'no such file')


def check_override(text: str) -> str:
    """Check one ``name:=value`` override (argparse type); return it unchanged."""
    name, sep, _ = text.partition(':=')
    if not sep or not name or any(c.isspace() for c in name):
        raise argparse.ArgumentTypeError(f'expected name:=value, got {text!r}')
    return text


@dataclasses.dataclass
class GraphOptions:
    """
    What graph to run: the typed form of the command line, for callers such as the demo.

    Attributes
    ----------
    model
        model file for the synthesis node (its ``model_path``); None leaves it to the
        parameter files.
    source
        the bridge's ``source`` parameter.
    duration
        seconds to run (None: until stopped).
    record
        JSON-lines file for joint_state_recorder (None: no recorder).
    record_bag
        the synthesis node's ``record_bag`` (None: no bag).
    config_dir
        folder of parameter files (None: the package's ``config/``).
    bridge
        start the bridge (False when TF comes from elsewhere, e.g. replay).
    bridge_params, synth_params, recorder_params
        ``name:=value`` overrides of each node, in order.

    """

    model: str | None = None
    source: str = 'simulated'
    duration: float | None = None
    record: str | None = None
    record_bag: str | None = None
    config_dir: str | None = None
    bridge: bool = True
    bridge_params: list = dataclasses.field(default_factory=list)
    synth_params: list = dataclasses.field(default_factory=list)
    recorder_params: list = dataclasses.field(default_factory=list)

    def __post_init__(self):
        for override in self.bridge_params + self.synth_params + self.recorder_params:
            try:
                check_override(override)
            except argparse.ArgumentTypeError as error:
                raise ValueError(str(error)) from None

    @property
    def recorded_file(self) -> str | None:
        """Return the recorder's JSON-lines file: the last ``output:=`` override wins."""
        if not self.record:
            return None
        output = last_override(self.recorder_params, 'output')
        return self.record if output is None else output

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> 'GraphOptions':
        """Return the options of a namespace from :func:`build_parser`."""
        return cls(model=args.model, source=args.source, duration=args.duration,
                   record=args.record, record_bag=args.record_bag,
                   config_dir=args.config_dir, bridge=not args.no_bridge,
                   bridge_params=list(args.bridge_param), synth_params=list(args.synth_param),
                   recorder_params=list(args.recorder_param))


def graph_children(options: GraphOptions) -> list:
    """Return the ChildSpecs of the graph ``options`` ask for."""
    config = Path(options.config_dir) if options.config_dir else default_config_dir()
    children = []
    if options.bridge:
        children.append(ChildSpec('bridge', 'finger_synth.nodes.kinect_bridge', 'kinect_bridge',
                                  params_files_for('kinect_bridge', config),
                                  [f'source:={options.source}'] + list(options.bridge_params)))
    synth = [f'model_path:={options.model}'] if options.model else []
    if options.record_bag:
        synth.append(f'record_bag:={options.record_bag}')
    children.append(ChildSpec('synthesis', 'finger_synth.nodes.finger_synth_node',
                              'finger_synth_node', params_files_for('finger_synth_node', config),
                              synth + list(options.synth_params)))
    if options.record:
        children.append(ChildSpec('recorder', 'finger_synth.nodes.joint_state_recorder',
                                  'joint_state_recorder',
                                  params_files_for('joint_state_recorder', config),
                                  [f'output:={options.record}'] + list(options.recorder_params)))
    return children


def child_environment() -> dict:
    """Return this process's environment, with this finger_synth importable by the children."""
    env = dict(os.environ)
    # Children run with `python -m`; from a source checkout that is not installed, the
    # package's parent folder must be on their path whatever their working directory.
    package_parent = str(Path(__file__).resolve().parents[2])
    paths = [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p]
    if package_parent not in paths:
        env['PYTHONPATH'] = os.pathsep.join([package_parent] + paths)
    return env


class Graph:
    """Start, watch and stop the children; forward their output to ``stream``."""

    def __init__(self, children: list, stream=None):
        self.children = children
        self.stream = stream or sys.stderr
        self.processes = {}
        self.early_exits = {}
        self.never_recorded = False
        self._threads = []
        self._lock = threading.Lock()

    def start(self):
        """Start every child, consumers first so that they hear the first messages."""
        env = child_environment()
        for child in reversed(self.children):
            process = subprocess.Popen(child.command(), stdout=subprocess.PIPE,
                                       stderr=subprocess.STDOUT, env=env,
                                       start_new_session=True)
            self.processes[child.name] = process
            thread = threading.Thread(target=self._forward, args=(child.name, process),
                                      daemon=True)
            thread.start()
            self._threads.append(thread)
            self._say(f'started {child.name} (pid {process.pid}): {" ".join(child.command())}')

    def _forward(self, name, process):
        for raw in process.stdout:
            line = raw.decode('utf-8', errors='replace').rstrip('\n')
            with self._lock:
                print(f'[{name}] {line}', file=self.stream, flush=True)

    def _say(self, text):
        with self._lock:
            print(f'[finger_synth_graph] {text}', file=self.stream, flush=True)

    def watch(self, duration: float | None, stop_event: threading.Event,
              record: str | None = None) -> None:
        """
        Return when ``duration`` s are over, ``stop_event`` is set, or a child died.

        With ``record`` (the recorder's JSON-lines file) the duration counts from its first
        line, so that start-up (seconds on a loaded machine) does not eat the recording; if
        none comes within STARTUP_TIMEOUT_S, ``never_recorded`` is set and the watch ends
        (with a duration only: without one the graph runs until it is stopped). A file left
        from an earlier run counts only once it has been written again.
        """
        started = time.monotonic()
        deadline = None if duration is None or record else started + duration
        recorded = not record
        before = _file_mark(record) if record else None
        while not stop_event.is_set():
            mark = None if recorded else _file_mark(record)
            if not recorded and mark is not None and mark[2] > 0 and mark != before:
                recorded = True
                deadline = None if duration is None else time.monotonic() + duration
            if (not recorded and duration is not None
                    and time.monotonic() - started > STARTUP_TIMEOUT_S):
                self.never_recorded = True
                self._say(f'no JointState recorded in {record} within '
                          f'{STARTUP_TIMEOUT_S:.0f} s: stopping the graph')
                return
            for name, process in self.processes.items():
                code = process.poll()
                if code is not None:
                    self.early_exits[name] = code
            if self.early_exits:
                for name, code in self.early_exits.items():
                    self._say(f'{name} exited early with code {code}: stopping the graph')
                return
            if deadline is not None and time.monotonic() >= deadline:
                return
            stop_event.wait(0.1)

    def stop(self) -> dict:
        """Stop every child still running, producers first; return {name: exit code}."""
        codes = {}
        for name in [c.name for c in self.children]:
            process = self.processes.get(name)
            if process is None:
                continue
            for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGKILL):
                if process.poll() is not None:
                    break
                try:
                    os.killpg(process.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    process.wait(timeout=STOP_GRACE)
                except subprocess.TimeoutExpired:
                    self._say(f'{name} did not stop on {sig.name}')
            codes[name] = process.wait()
        for thread in self._threads:
            thread.join(timeout=2.0)
        return codes


def _file_mark(path):
    """Return ``(inode, mtime ns, size)`` of ``path``, or None while it does not exist."""
    try:
        status = os.stat(path)
    except OSError:  # not created yet
        return None
    return status.st_ino, status.st_mtime_ns, status.st_size


def run_graph(children: list, duration: float | None, stream=None,
              stop_event: threading.Event | None = None, record: str | None = None) -> int:
    """
    Run the graph until the duration, a stop request or a death; return the exit code.

    ``record``: the recorder's file; the duration then counts from its first line
    (:meth:`Graph.watch`), and with a duration no line within STARTUP_TIMEOUT_S is a failure.
    """
    graph = Graph(children, stream)
    stop_event = stop_event or threading.Event()
    try:
        graph.start()
        graph.watch(duration, stop_event, record)
    finally:
        codes = graph.stop()
    failed = dict(graph.early_exits)
    failed.update({n: c for n, c in codes.items() if n not in failed and c not in CLEAN_EXITS})
    graph._say('stopped: ' + ', '.join(f'{n} {c}' for n, c in codes.items()))
    if failed:
        graph._say('failed: ' + ', '.join(f'{n} (exit {c})' for n, c in failed.items()))
        return 1
    return 1 if graph.never_recorded else 0


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser of finger_synth_graph."""
    parser = argparse.ArgumentParser(
        prog='finger_synth_graph', description=__doc__.split('\n\n')[0].strip(),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--model', help='model file for the synthesis node (model_path; '
                        'required unless --synth-param model_path:=FILE or a parameter file '
                        'of --config-dir sets it)')
    parser.add_argument('--source', default='simulated',
                        help="bridge source (default 'simulated')")
    parser.add_argument('--duration', type=float, default=None,
                        help='seconds to run (default: until Ctrl-C); with --record counted '
                             'from the first recorded message, so start-up does not shorten '
                             f'the recording (none within {STARTUP_TIMEOUT_S:.0f} s: exit 1); '
                             'without, from the start of the processes')
    parser.add_argument('--record', metavar='JSONL',
                        help='run joint_state_recorder writing this JSON-lines file')
    parser.add_argument('--record-bag', metavar='DIR',
                        help="the synthesis node's record_bag (rosbag2 directory)")
    parser.add_argument('--config-dir', help='folder of parameter files (default: the '
                        "package's config/)")
    parser.add_argument('--no-bridge', action='store_true',
                        help='do not start the bridge (TF comes from elsewhere, e.g. replay)')
    for option, node in (('bridge', 'kinect_bridge'), ('synth', 'finger_synth_node'),
                         ('recorder', 'joint_state_recorder')):
        parser.add_argument(f'--{option}-param', action='append', default=[],
                            type=check_override, metavar='NAME:=VALUE',
                            help=f'parameter override for {node} (repeatable)')
    return parser


def main(argv=None) -> int:
    """Console script entry point."""
    parser = build_parser()
    options = GraphOptions.from_args(parser.parse_args(argv))
    if options.duration is not None and not 0 < options.duration < float('inf'):  # nan: never
        parser.error(f'argument --duration: expected a finite number of seconds > 0, got '
                     f'{options.duration:g}')
    try:
        children = graph_children(options)
        synthesis = next(child for child in children if child.name == 'synthesis')
        if not model_is_given(synthesis):
            parser.error('--model is required (the model file from finger_synth train; or '
                         '--synth-param model_path:=FILE, or model_path in a --config-dir file)')
        problem = model_problem(options, synthesis)
        if problem:
            parser.error(problem)
    except ValueError as error:
        print(f'finger_synth_graph: {error}', file=sys.stderr)
        return 2
    stop_event = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop_event.set())
    return run_graph(children, options.duration, stop_event=stop_event,
                     record=options.recorded_file)


if __name__ == '__main__':
    sys.exit(main())
