"""Evidence for the shipped 3-D variants (`chaos_mj.experiments.variant_evidence`)."""

import sys

from chaos_mj.experiments.variant_evidence import main

if __name__ == "__main__":
    sys.exit(main())
