"""The ``armsim`` command's first line of Python: Ctrl-C and SIGTERM are ours from here on.

Until :func:`sim.app.cli.main` installs the handlers that unwind the work
(:mod:`sim.app.stop`), the command is importing: nothing is written yet, so a signal then
prints the one line and ends the process at once (exit 130 / 143) instead of Python's
KeyboardInterrupt traceback from inside some import. (Before this module runs, in the
interpreter's own ~20 ms of start-up, Python's defaults apply.)"""

import os
import signal

from sim.app.stop import EXIT_CODES, MESSAGES  # (signal and threading only: nothing heavy)


def _early(signum, frame) -> None:
    os.write(2, MESSAGES[signum].encode() + b"\n")
    os._exit(EXIT_CODES[signum])


for _signum in EXIT_CODES:
    signal.signal(_signum, _early)


def main() -> int:
    from sim.app.cli import main as cli_main

    return cli_main()
