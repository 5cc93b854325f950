"""Straight-line speed and turn rate of a robot variant (`chaos_mj.experiments.kinematics`)."""

import sys

from chaos_mj.experiments.kinematics import main

if __name__ == "__main__":
    sys.exit(main())
