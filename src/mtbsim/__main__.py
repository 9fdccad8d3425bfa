"""``python -m mtbsim``: the ``mtbsim`` command (:func:`mtbsim.app.cli.main.main`)."""

import sys

from mtbsim.app.cli.main import main

sys.exit(main())
