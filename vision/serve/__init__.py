"""The vision loop served: to browsers (``vision serve``: the viewer, the colour-calibration and
labelling pages, their WebSocket protocol and Python client) and to Foxglove (``--foxglove``).

``frame_server``
    ``FrameServer``: the aiohttp app, its pages and WebSocket, each client's newest frame; it
    wires the rooms below together.
``vision_loop``
    The camera and the pipeline on their own thread, each frame's snapshot handed on.
``calibration_edits``, ``live_calibration``, ``class_ranges``, ``auto_calibration``
    The calibration page's requests; the config being edited and its table; a colour class's
    ranges from a frame's pixels; every class from one frame without a click.
``recording_control``, ``camctl_link``
    The viewer's record button; the calibration daemon's state for the viewer.
``label_desk``
    The labelling page over a ``file://`` camera's frames.
``stream_protocol``, ``stream_encoding``, ``server_requests``, ``server_security``,
``server_limits``, ``frame_client``
    The protocol (messages, payloads, requests), who may connect, the caps on clients, and a
    Python client.
``foxglove_live``
    The same frames and detections on Foxglove's WebSocket protocol.

The detection core (``vision``) knows nothing of this package.
"""
