import pytest

from roadside.twin.synthetic import write_synthetic_dataset


@pytest.fixture(scope="session")
def synthetic_root(tmp_path_factory):
    """A small synthetic dataset (3 scenarios x 4 frames, the last scenario the test split)."""
    return write_synthetic_dataset(tmp_path_factory.mktemp("synthetic"), frames_per_scenario=4, scenarios=3, seed=1,
                                   vehicles=14)
