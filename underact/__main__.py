"""``python -m underact``: the command line, as the ``underact`` command."""

from .apps.cli import main

if __name__ == "__main__":  # importing the module (as the wheel's check does) runs nothing
    raise SystemExit(main())
