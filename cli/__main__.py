"""``python -m mcepm.cli`` is the ``mcepm`` console script."""

import sys

from mcepm.cli import main

sys.exit(main())
