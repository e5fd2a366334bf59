"""``python -m exo_pin.cli``: the ``exo-pin`` command."""

import sys

from . import main

sys.exit(main())
