"""The Bioloid port (thesis section 5.2): Micro-Rato posts, beacon and walls, servo poses,
maze runs. Imports ``hal``, ``vision`` and ``camera_ctl``; nothing imports it."""
