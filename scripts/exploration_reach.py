"""How far does an untrained learner's own exploration carry the robot? (`chaos_mj.experiments.exploration_reach`)."""

import sys

from chaos_mj.experiments.exploration_reach import main

if __name__ == "__main__":
    sys.exit(main())
