from __future__ import annotations

import os

import pytest
import torch

# Two cores: keep tests from oversubscribing them.
torch.set_num_threads(min(2, os.cpu_count() or 1))


@pytest.fixture
def results_dir(tmp_path):
    return tmp_path / "results"
