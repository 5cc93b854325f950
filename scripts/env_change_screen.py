"""Does an environment change break a learned policy, and is it re-learned?
(`chaos_mj.experiments.env_change`)."""

import sys

from chaos_mj.experiments.env_change import main

if __name__ == "__main__":
    sys.exit(main())
