"""``sim://``: the simulated worlds by name (the URI's host)."""

from __future__ import annotations

from hal.camera import Camera
from hal.errors import CameraUriError
from hal.sim.camera import open_spl_camera
from hal.sim.maze import open_maze_camera
from hal.uri import CameraUri

WORLDS = {"spl": open_spl_camera, "maze": open_maze_camera}


def open_sim_camera(uri: CameraUri) -> Camera:
    """Open a ``sim://WORLD?...`` URI (``spl`` or ``maze``; see each one's module)."""
    opener = WORLDS.get(uri.host)
    if opener is None:
        raise CameraUriError(
            f"camera URI {uri.text!r}: unknown simulated world {uri.host!r}; "
            f"known: {', '.join(WORLDS)}"
        )
    return opener(uri)
