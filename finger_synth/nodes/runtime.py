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
What every node's ``main()`` shares: start-up errors, signals, spinning and a clean stop.

A node's constructor raises :class:`StartupError` when it cannot start (bad parameter,
unreadable model or bag, port in use): :func:`run_node` logs the message, without a
traceback, and returns exit status 1. SIGINT and SIGTERM (what ``ros2 launch``, systemd and
docker send) are handled alike: during start-up a signal abandons it; while running, the spin
loop ends between two callbacks, so that no callback meets a shut-down context. Then the node
is destroyed (its ``destroy_node`` closes sources and flushes bags), rclpy shuts down and the
exit status is 0. rclpy's own signal handlers are not installed: they shut the context down
under a running callback (``publisher's context is invalid``). ``-h``/``--help`` before any
``--ros-args`` prints the node's usage and parameter table
(:func:`~finger_synth.nodes.command_line.node_help`) and exits 0 without initialising rclpy;
``--ros-args`` that rcl cannot parse are one FATAL line and exit status 1.
"""

import contextlib
import signal
import sys
import threading
from typing import Callable

from finger_synth.nodes.command_line import help_requested, node_help, RCLError, ros_args_error
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
SPIN_TIMEOUT_S = 0.1  # how long a stop request waits at most for the spin loop to see it


# Set while a node that failed to start is destroyed: a stop signal then only asks to stop,
# as it does once running, so that a bag or a log being closed is not cut off half-written.
_CLEANING_UP = threading.Event()


class StartupError(RuntimeError):
    """A node cannot start (bad parameter, model file, bag, source); the message says why."""


@contextlib.contextmanager
def destroyed_on_failure(node):
    """
    Destroy ``node`` when the block raises, then let the error go on.

    For the body of a node's constructor: a node whose constructor raised is never returned,
    so no caller could destroy it, and its subscriptions, publishers, timers and an open
    source's socket would stay alive in the process (a test, a composed launch) until it ends.
    ``destroy_node`` must therefore cope with a node built only in part.
    """
    try:
        yield
    except BaseException:
        _CLEANING_UP.set()
        try:
            node.destroy_node()
        except Exception as cleanup:  # noqa: B902 - the start-up error is the one to report
            node.get_logger().error(f'cleaning up after a failed start: '
                                    f'{type(cleanup).__name__}: {cleanup}')
        finally:
            _CLEANING_UP.clear()
        raise


class _Stopped(BaseException):
    """A stop signal arrived during start-up (a BaseException, as KeyboardInterrupt is)."""


def spin_until(node, stop: threading.Event, done: Callable[[], bool] = lambda: False,
               executor_class: Callable = SingleThreadedExecutor) -> None:
    """
    Spin ``node`` until ``stop`` is set or ``done()`` is true, checking between callbacks.

    Parameters
    ----------
    node
        the rclpy Node.
    stop
        set by the signal handler of :func:`run_node`.
    done
        the node's own end condition (e.g. the recorder's ``max_messages``).
    executor_class
        makes the executor from ``context=`` (default SingleThreadedExecutor; the synthesis
        node passes :func:`fastest_executor`).

    """
    executor = executor_class(context=node.context)
    executor.add_node(node)
    try:
        while not stop.is_set() and not done():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=SPIN_TIMEOUT_S)


def fastest_executor(context):
    """
    Return rclpy's EventsExecutor where it exists (Jazzy), else a SingleThreadedExecutor.

    The events executor dispatches from C++; SingleThreadedExecutor rebuilds its wait set in
    Python on every ``spin_once``. Seen here (loaded machine), one publish plus one
    ``spin_once`` that delivers it: 0.05 ms with the events executor, 0.5 ms without.
    """
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        return SingleThreadedExecutor(context=context)
    # It enables faulthandler on sys.stderr, which needs a file descriptor: give it the
    # process's own where stderr is captured without one (pytest's capsys, a notebook).
    with contextlib.redirect_stderr(sys.__stderr__):
        return EventsExecutor(context=context)


def run_node(name: str, make_node: Callable[[], object], table: dict, args=None,
             run: Callable[[object, threading.Event], None] | None = None) -> int:
    """
    Initialise rclpy, build the node, run it until a stop signal, and shut down; return 0 or 1.

    Parameters
    ----------
    name
        the node's name, for the start-up error message.
    make_node
        builds the node; raises :class:`StartupError` when it cannot start.
    table
        the node's parameters ``{name: (default, description)}``, shown by ``--help``.
    args
        command-line arguments for ``rclpy.init`` (None: ``sys.argv``).
    run
        ``run(node, stop)`` runs the node until ``stop`` is set or it is done (default:
        :func:`spin_until`).

    Returns
    -------
    0 when the node ran and stopped (a signal, or its own end), or printed its help; 1 when
    it could not start.

    """
    if help_requested(sys.argv if args is None else args):
        print(node_help(name, table), end='')
        return 0
    stop = threading.Event()
    phase = ['starting']

    def on_signal(signum, frame):
        stop.set()
        if phase[0] == 'starting' and not _CLEANING_UP.is_set():
            phase[0] = 'stopping'  # once: a second signal must not cut the clean-up short
            raise _Stopped(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, on_signal) for sig in STOP_SIGNALS}
    node = None
    try:
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        except RCLError as error:  # --ros-args that rcl cannot parse, a missing params file
            rclpy.logging.get_logger(name).fatal(ros_args_error(error))
            return 1
        try:
            node = make_node()
        except StartupError as error:
            rclpy.logging.get_logger(name).fatal(str(error))
            return 1
        phase[0] = 'running'
        (run or spin_until)(node, stop)
        return 0
    except _Stopped:
        return 0
    finally:
        phase[0] = 'stopping'
        try:
            if node is not None:
                node.destroy_node()
        finally:
            rclpy.try_shutdown()
            for sig, handler in previous.items():
                signal.signal(sig, handler)
