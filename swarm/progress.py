"""A progress line that is redrawn in place on a terminal and printed as plain lines elsewhere (a
pipe, a log file, CI), with other output kept on lines of its own above it."""

from __future__ import annotations

import sys
import threading
from typing import TextIO

CLEAR = "\r\x1b[K"  # back to the line's start, clear to its end


class Progress:
    """The progress of a run on ``stream`` (stdout by default).

    :meth:`show` replaces the line (a terminal) or prints it (anything else); :meth:`say` prints a
    line of its own (an event, a warning) above the progress line; :meth:`end` leaves the last
    progress line on the screen. Thread-safe: events may come from Zenoh's threads.
    """

    def __init__(self, stream: TextIO | None = None):
        self.stream = stream or sys.stdout
        self.live = self.stream.isatty()
        self._text = ""  # the progress line on the screen, if live
        self._lock = threading.Lock()

    def show(self, text: str) -> None:
        """Put ``text`` as the progress line."""
        with self._lock:
            if self.live:
                self.stream.write(CLEAR + text)
                self.stream.flush()
                self._text = text
            else:
                print(text, file=self.stream, flush=True)

    def say(self, text: str, stream: TextIO | None = None) -> None:
        """Print ``text`` as a line of its own (on ``stream``, stderr by default), the progress line below it."""
        with self._lock:
            if self._text:
                self.stream.write(CLEAR)
                self.stream.flush()
            print(text, file=stream or sys.stderr, flush=True)
            if self._text:
                self.stream.write(self._text)
                self.stream.flush()

    def end(self) -> None:
        """Leave the progress line as it is and go on below it."""
        with self._lock:
            if self._text:
                self.stream.write("\n")
                self.stream.flush()
                self._text = ""
