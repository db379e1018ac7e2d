"""``python -m spacerl.cli``: the ``spacerl`` command."""

import sys

from spacerl.cli import main

sys.exit(main())
