"""Does a learned policy head for the goal, near and far? (`chaos_mj.experiments.goal_approach`)."""

import sys

from chaos_mj.experiments.goal_approach import main

if __name__ == "__main__":
    sys.exit(main())
