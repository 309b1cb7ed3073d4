"""Every exception armsim raises on purpose, in one place. Every message says what was wrong and
what is allowed. The CLI prints an :class:`ArmsimError` in one line, without a traceback (exit
code 2, a user error); anything else is a bug (exit code 1)."""


class ArmsimError(Exception):
    """Base class of every error armsim raises on purpose (the CLI prints these without traceback)."""


class RobotFileError(ArmsimError):
    """A robot definition (built-in name or robot file) is unknown or malformed."""


class ScenarioError(ArmsimError):
    """A scenario file is malformed: the message names the file and the key path."""


class IKError(ArmsimError):
    """Inverse kinematics was asked something impossible (bad weights, bad target shape)."""


class PSOError(ArmsimError, ValueError):
    """Invalid PSO arguments."""


class TrajectoryError(ArmsimError):
    """A trajectory cannot be built (bad waypoints, limits, or an IK branch jump)."""


class PlanningError(ArmsimError):
    """No acceptable path: unreachable waypoint, waypoint in collision, or no free path.

    ``segment`` (0-based) and ``endpoints`` ((2, n) joint configurations) say which segment
    found no free path, when that was the cause (else None)."""

    def __init__(self, message: str, *, segment: int | None = None, endpoints=None):
        super().__init__(message)
        self.segment = segment
        self.endpoints = endpoints


class SimulationError(ArmsimError):
    """The MuJoCo simulation diverged or raised a warning; no result is reported."""


class RenderError(ArmsimError):
    """No off-screen GL backend could be started, or the video could not be written."""


class SweepError(ArmsimError):
    """A sweep cannot go on as asked: another study in its folder, a database that is not one,
    a --set that does not fit, a scheduler that does not answer or whose workers cannot see
    the files."""


class OutputError(ArmsimError):
    """An output folder cannot be made: an unwritable place, a name the filesystem refuses."""


class OutputExistsError(OutputError):
    """The output folder exists and --force was not given."""


class ViewError(ArmsimError):
    """``armsim view`` cannot show a run here (no display, not a run folder)."""
