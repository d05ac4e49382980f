"""``python -m hdmesh`` is the same as the ``hdmesh`` command."""

import sys

from hdmesh.cli import main

sys.exit(main())
