"""``python -m underact``: the command line, as the ``underact`` command."""

from .apps.cli import main

raise SystemExit(main())
