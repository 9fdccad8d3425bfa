"""``python -m mtbsim``: the ``mtbsim`` command (:func:`mtbsim.app.cli.main`)."""

import sys

from mtbsim.app.cli import main

sys.exit(main())
