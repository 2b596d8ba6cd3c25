import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from hitl_study.sim.world import World  # noqa: E402


@pytest.fixture
def world():
    w = World()
    yield w
    w.close()
