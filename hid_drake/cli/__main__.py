"""``python -m hid_drake.cli``: the ``hid-drake`` command."""

import sys

from hid_drake.cli import main

sys.exit(main())
