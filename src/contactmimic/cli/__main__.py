"""``python -m contactmimic.cli``: the same as the ``contactmimic`` command."""

import sys

from contactmimic.cli import main

sys.exit(main())
