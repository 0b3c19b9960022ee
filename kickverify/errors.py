"""The package's own exceptions.

Every error a user can cause (a bad file, an unknown joint, an unreachable ball, limits that make
the kick impossible) is one of these. The CLI prints ``str(error)`` as one line and exits with
status 2; anything else escaping to the CLI is a bug in kickverify.
"""


class KickverifyError(Exception):
    """Base class. The message names the problem and, where there is one, the fix."""


class RobotFileError(KickverifyError):
    """A robot description (TOML, URDF, MJCF) is missing, malformed or inconsistent."""


class SpecError(KickverifyError):
    """A KickSpec value is missing, non-finite or outside what the kick can use."""


class TrajectoryFileError(KickverifyError):
    """A saved KickTrajectory cannot be read."""


class InfeasibleKickError(KickverifyError):
    """No kick exists under the given limits (ball out of reach, torque too weak, ...)."""


class BridgeError(KickverifyError):
    """The compiled Pinocchio->CasADi bridge is missing or was built against other versions."""


class OutputError(KickverifyError):
    """An output file or directory cannot be written."""
