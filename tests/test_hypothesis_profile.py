"""Every hypothesis test is derandomised: the default profile of tests/conftest.py."""

import os

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st


@pytest.mark.skipif(os.environ.get("HYPOTHESIS_PROFILE", "gnt_slam") != "gnt_slam",
                    reason="another hypothesis profile was chosen")
def test_default_profile_is_derandomised_without_a_database():
    assert settings.default.derandomize and settings.default.database is None
    assert settings(max_examples=5).derandomize  # a test's own settings inherit it

    def draw() -> list[int]:
        seen: list[int] = []

        @settings(max_examples=20)
        @given(st.integers(0, 10**9))
        def record(x: int) -> None:
            seen.append(x)

        record()
        return seen

    assert draw() == draw()  # the same examples on every run
