"""``python -m lgcf`` runs the ``lgcf`` command line."""

import sys

from .cli import main

sys.exit(main())
