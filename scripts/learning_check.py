"""Does every seed learn, and how chaotic does it stay? The checks of a finished sweep (`chaos_mj.experiments.learning_check`)."""

import sys

from chaos_mj.experiments.learning_check import main

if __name__ == "__main__":
    sys.exit(main())
