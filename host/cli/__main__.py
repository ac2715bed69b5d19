"""``python -m host.cli``: the ``rotorfdi`` command."""

import sys

from host.cli import main

sys.exit(main())
