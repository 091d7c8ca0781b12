"""Shared test settings: deterministic, CPU, no hypothesis deadlines on a shared 2-core machine."""
import os
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, settings

settings.register_profile("ci", deadline=None, max_examples=60, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

torch.set_num_threads(1)  # 2 threads on a shared 2-core machine are much slower, and results vary

REAL_DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "real"  # ../shared beside the checkout


@pytest.fixture(autouse=True)
def _seed_everything():
    torch.manual_seed(0)
    np.random.seed(0)
    yield


@pytest.fixture
def real_data_dir(request) -> Path:
    """../shared/data/real beside the checkout: released third-party files, read by the format
    checks (marked ``thirdparty``, and only by them) and never copied; those checks skip without it."""
    if request.node.get_closest_marker("thirdparty") is None:
        pytest.fail("only tests marked thirdparty (checks of third-party file formats) may read ../shared")
    if not REAL_DATA.is_dir():
        pytest.skip("../shared/data/real is not beside this checkout (third-party format checks)")
    return REAL_DATA
