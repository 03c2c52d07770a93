"""The ground floor: helpers every package of the project shares, and nothing else.

``hal``, ``vision``, ``camera_ctl``, ``bioloid`` and ``rtdb`` all stand on it; it imports none
of them. What lives here is not about cameras, vision or servos:

``common.errors``
    ``Error``, the root of every package's error family, so a command reports any of them as
    one line.
``common.datafile``
    The project's TOML data files: reading, checking, writing.
``common.atomic``
    Crash-safe file writes.
``common.lazy``
    Sequences whose items are made when read.
``common.commandline``
    What the commands share: argument types, and turning errors into one line.
``common.control_socket``
    A local daemon's control socket seen from outside: where it is, one request to it.
"""
