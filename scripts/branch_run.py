"""Branch a run at one of its checkpoints with learner fields changed (`chaos_mj.experiments.branch`)."""

import sys

from chaos_mj.experiments.branch import main

if __name__ == "__main__":
    sys.exit(main())
