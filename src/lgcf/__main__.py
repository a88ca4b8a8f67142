"""``python -m lgcf`` runs the ``lgcf`` command line."""

from .cli import run

run()
