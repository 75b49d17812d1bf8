"""``python -m mjcplan``: the same command line as ``mjcplan``."""

import sys

from .cli import main

sys.exit(main())
