"""Can the robot turn away from a wall it is pushing against? (`chaos_mj.experiments.wall_turn`)."""

import sys

from chaos_mj.experiments.wall_turn import main

if __name__ == "__main__":
    sys.exit(main())
