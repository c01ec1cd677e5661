"""How ``hoi-assist`` fails: one ``error:`` line on stderr and an exit status that says which kind.

====  ===========================================================================================
code  meaning
====  ===========================================================================================
0     done
1     a failure while working: an episode or fold that raised, a file that could not be written
      once the work had begun (the work finished so far is kept and named)
2     the command line was refused before any work began: an option out of range, an unknown
      name, a file an option names that is missing or not valid (dataset, checkpoint, config,
      results), an output path that cannot be written (argparse's own refusals exit 2 as well)
130   interrupted (Ctrl-C): what was finished is kept, and the message says where
====  ===========================================================================================

A command checks everything it can inside :func:`refusing` before it starts working, so a
mistake costs no time and is told apart from a failure of the work itself.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

EXIT_DONE = 0
EXIT_FAILED = 1
EXIT_REFUSED = 2
EXIT_INTERRUPTED = 130

#: The exceptions that carry a message meant for the user (anything else is a bug: traceback).
USER_ERRORS = (ValueError, KeyError, OSError, RuntimeError)


class Refused(Exception):
    """The command line is refused before any work began (exit status :data:`EXIT_REFUSED`)."""


def message(err: BaseException) -> str:
    """The one-line message of ``err`` (a ``KeyError``'s without its quotes, an ``OSError``'s
    without its errno prefix)."""
    if isinstance(err, KeyError) and err.args:
        return str(err.args[0])
    if isinstance(err, OSError) and err.strerror:  # without the "[Errno N]" prefix
        return err.strerror + (f": {err.filename}" if err.filename else "")
    text = str(err) or type(err).__name__
    return " ".join(text.split())


@contextmanager
def refusing() -> Iterator[None]:
    """The checks a command makes before it works: a user error raised inside is a :class:`Refused`."""
    try:
        yield
    except USER_ERRORS as err:
        raise Refused(message(err)) from err
