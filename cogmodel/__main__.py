"""``python -m cogmodel`` is the ``cogmodel`` command."""

import sys

from cogmodel.cli import main

sys.exit(main())
