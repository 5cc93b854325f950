"""Side by side on reach_avoid: the chaotic learner, the conventional noise baseline and PPO (`chaos_mj.experiments.compare`)."""

import sys

from chaos_mj.experiments.compare import main

if __name__ == "__main__":
    sys.exit(main())
