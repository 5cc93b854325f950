"""Does the learner learn? Train several seeds on the sweep's runner and print a per-seed table (`chaos_mj.experiments.seeds`)."""

import sys

from chaos_mj.experiments.seeds import main

if __name__ == "__main__":
    sys.exit(main())
