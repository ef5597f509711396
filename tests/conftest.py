"""Test helpers shared across the test folders (``shared_models``) import from the tests folder itself."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
