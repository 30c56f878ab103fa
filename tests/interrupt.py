"""Shared test helpers: interrupting runs like Ctrl-C (a progress callback; a child process)."""
import signal


class StopAfter:
    """Raises KeyboardInterrupt on the (n + 1)-th progress update."""

    def __init__(self, n):
        self.n, self.calls = n, 0

    def __call__(self, done, total):
        self.calls += 1
        if self.calls > self.n:
            raise KeyboardInterrupt


def ctrl_c_reaches_the_child() -> None:
    """``preexec_fn`` of a child the test will send SIGINT, as a terminal's Ctrl-C would.

    A shell that starts the suite in the background (``cmd &``) leaves SIGINT ignored, and a
    child that inherits that rightly ignores Ctrl-C; the test is about a foreground run.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
