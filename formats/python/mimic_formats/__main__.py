"""``python -m mimic_formats``: the ``mimic-formats`` CLI."""

import sys

from .cli import main

sys.exit(main())
