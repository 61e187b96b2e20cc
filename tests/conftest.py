"""Test session set-up: Ctrl-C reaches the tests that send it, also when pytest was started with SIGINT
ignored (a background job started with ``nohup`` or ``&`` from a non-interactive shell): Python then
installs no KeyboardInterrupt handler, and neither does a child it starts."""

from __future__ import annotations

import signal


def pytest_configure() -> None:
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        # Children inherit the handler's disposition (default, not ignored) through exec.
        signal.signal(signal.SIGINT, signal.default_int_handler)
