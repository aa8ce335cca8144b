"""``python -m hybrid8 ...`` is the same as the ``hybrid8`` command."""
import sys

from .app.cli import main

if __name__ == "__main__":
    sys.exit(main())
