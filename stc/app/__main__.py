"""``python -m stc.app``: the ``stc`` command."""

import sys

from stc.app.cli import main

sys.exit(main())
