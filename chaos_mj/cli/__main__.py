"""``python -m chaos_mj.cli``: the same as the ``chaos-mj`` console script."""

import sys

from chaos_mj.cli import main

sys.exit(main())
