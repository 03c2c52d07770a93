"""``python -m vision.cli``: the ``vision`` command."""

from vision.cli import main

raise SystemExit(main())
