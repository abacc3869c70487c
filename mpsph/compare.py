"""`python -m mpsph.compare SUMMARY`: a run's summary beside its references (mpsph.app.compare)."""
import sys

from mpsph.app.compare import main

if __name__ == "__main__":
    sys.exit(main())
