"""Why does a run's policy get better or worse? Roll each checkpoint out and print diagnostics (`chaos_mj.experiments.diagnose`)."""

import sys

from chaos_mj.experiments.diagnose import main

if __name__ == "__main__":
    sys.exit(main())
