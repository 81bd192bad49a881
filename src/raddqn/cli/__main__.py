"""``python -m raddqn.cli``: the ``raddqn`` command."""

import sys

from .main import main

sys.exit(main())
