"""``python -m colony`` runs the ``colony`` command."""

import sys

from colony.cli import main

sys.exit(main())
