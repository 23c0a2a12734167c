"""``python -m stackelberg_irl.cli``: the ``usv-stackelberg`` command line."""

import sys

from . import main

sys.exit(main())
