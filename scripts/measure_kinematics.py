"""How closely do the robot's wheels follow a command that changes every step? (`chaos_mj.experiments.kinematics`)."""

import sys

from chaos_mj.experiments.kinematics import main

if __name__ == "__main__":
    sys.exit(main())
