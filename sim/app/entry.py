"""The ``armsim`` command's first line of Python: Ctrl-C and SIGTERM are ours from here on.

Until :func:`sim.app.cli.main` installs the handlers that unwind the work
(:mod:`sim.app.stop`), the command is importing: nothing is written yet, so a signal then
prints the one line and ends the process at once (exit 130 / 143) instead of Python's
KeyboardInterrupt traceback from inside some import. (Before this module runs, in the
interpreter's own ~20 ms of start-up, Python's defaults apply.)"""

import os
import signal

_LINES = {
    signal.SIGINT: (130, b"armsim: interrupted; nothing half-written was left\n"),
    signal.SIGTERM: (143, b"armsim: terminated (SIGTERM); nothing half-written was left\n"),
}


def _early(signum, frame) -> None:
    code, line = _LINES[signum]
    os.write(2, line)
    os._exit(code)


for _signum in _LINES:
    signal.signal(_signum, _early)


def main() -> int:
    from sim.app.cli import main as cli_main

    return cli_main()
