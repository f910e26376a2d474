"""Where the benchmarks run from: the project root and the default clip."""
import os

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_FILE = os.path.join(ROOT, "assets", "models", "01_01.bvh")
