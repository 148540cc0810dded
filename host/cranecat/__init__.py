"""cranecat: host toolkit for the cranecat EtherCAT crane slaves."""
from pathlib import Path

__version__ = "0.1.0"

# Repository root when running from a checkout (host/cranecat/__init__.py -> repo/).
REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_YAML = REPO_ROOT / "esi" / "slaves.yaml"
DEFAULT_SEGMENT_YAML = REPO_ROOT / "esi" / "segment.yaml"

