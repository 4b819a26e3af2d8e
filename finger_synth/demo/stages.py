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
Run the demo's stages in order, with progress on stderr and one clear error when one fails.

Each stage prints ``[demo] (i/n) <what> ...`` when it starts and ``... done in X s`` when it
ends; an exception inside a stage becomes a :class:`StageError` that names the stage, so the
command can print one line and exit non-zero instead of a traceback.
"""

import contextlib
import sys
import time


class StageError(RuntimeError):
    """A demo stage failed; ``stage`` names it and ``str()`` says why."""

    def __init__(self, stage, message):
        super().__init__(f'stage "{stage}" failed: {message}')
        self.stage = stage


class StageRunner:
    """
    Announce, time and guard the stages of a run.

    Parameters
    ----------
    names
        the stage names in order (for the ``(i/n)`` counter).
    stream
        where progress goes (default stderr).

    """

    def __init__(self, names, stream=None):
        self.names = list(names)
        self.stream = stream or sys.stderr
        self.timings = {}
        self.started = time.monotonic()

    def say(self, text):
        """Print one progress line."""
        print(f'[demo] {text}', file=self.stream, flush=True)

    @contextlib.contextmanager
    def stage(self, name, what):
        """Context of one stage: announce, time, and turn any failure into StageError."""
        index = self.names.index(name) + 1
        self.say(f'({index}/{len(self.names)}) {what} ...')
        start = time.monotonic()
        try:
            yield
        except StageError:
            raise
        except KeyboardInterrupt:
            raise StageError(name, 'interrupted') from None
        except Exception as error:  # noqa: B902 - every failure is reported, none escapes
            raise StageError(name, f'{type(error).__name__}: {error}') from error
        self.timings[name] = time.monotonic() - start
        self.say(f'({index}/{len(self.names)}) {name} done in {self.timings[name]:.1f} s')

    @property
    def total_s(self):
        """Seconds since the runner was created."""
        return time.monotonic() - self.started
