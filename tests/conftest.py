import sys
from pathlib import Path

# helpers shared by the plant tests (the hand-linearised model) import by module name
sys.path.insert(0, str(Path(__file__).parent / "plant"))
