"""``python -m nutrunner_helpers.bench``: runs :mod:`nutrunner_helpers.tools.bench` (kept for the README and CI)."""
import sys

from .tools.bench import main

if __name__ == "__main__":
    sys.exit(main())
