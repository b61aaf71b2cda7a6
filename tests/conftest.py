"""Test-suite settings: hypothesis runs derandomised (seeded) and without per-example deadlines,
since the first example of a test also pays for loading the compiled kernels; the cache of
parsed DBC files lives in the session's temporary folder, not the user's."""

from collections.abc import Iterator

import pytest
from hypothesis import settings

settings.register_profile("mu_can", derandomize=True, deadline=None, print_blob=True)
settings.load_profile("mu_can")


@pytest.fixture(scope="session", autouse=True)
def _private_cache_home(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.mktemp("cache-home")))
        patch.delenv("CACHE_DIRECTORY", raising=False)
        yield
