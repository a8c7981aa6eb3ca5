"""``python -m app``: the ``vibring`` command line."""

import sys

from app.cli import main

sys.exit(main())
