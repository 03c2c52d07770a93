"""The root of the project's errors.

Each package keeps its own family (``hal.HalError``, ``vision.VisionError``,
``camera_ctl.CameraControlError``, ``rtdb.RtdbError``), and every family stands on ``Error``:
its message is one line a user can act on, and a command prints it as such
(``common.commandline.run``) without knowing the package that raised it.
"""


class Error(Exception):
    """Root of every error the project's libraries raise on purpose; the message says what
    went wrong and what to do."""
