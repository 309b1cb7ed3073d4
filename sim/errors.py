"""The simulator side's exceptions (the planner's are in :mod:`planners.errors`)."""

from planners.errors import ArmsimError


class SimulationError(ArmsimError):
    """The MuJoCo simulation diverged or raised a warning; no result is reported."""


class RenderError(ArmsimError):
    """No off-screen GL backend could be started, or the video could not be written."""
