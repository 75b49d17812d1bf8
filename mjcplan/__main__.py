"""``python -m mjcplan``: the same command line as ``mjcplan``."""

import sys

from mjcplan.cli import main

sys.exit(main())
